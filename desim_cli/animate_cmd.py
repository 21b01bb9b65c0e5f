"""``desim-uav animate``: a GIF of one run's UAV trajectories over the grid."""

from __future__ import annotations

from desim_cli.args import nonneg_int, positive_int
from desim_cli.paths import out_file
from desim_cli.progress import slot_progress
from desim_uav.errors import DesimError
from desim_uav.prediction import predictor_names

DEFAULT_SLOTS = 200


def add_parser(sub) -> None:
    p = sub.add_parser(
        "animate",
        help="write a GIF of UAV trajectories, device activity and AoI for one run",
        description="Simulate one run and draw it slot by slot: grid points, the BS at the centre, the "
        "corner depots, devices coloured by AoI (red rim: active), each UAV with a short trail, a dashed "
        "line to the device it serves (to the BS when it is away recharging) and its mode "
        "(circle serving, triangle flying home, plus charging).",
    )
    p.add_argument("--scenario", "-s", required=True, help="preset name or path to a .toml file")
    p.add_argument("--policy", "-p", required=True, help="policy name, optionally with a predictor: greedy@fa")
    p.add_argument("--slots", "-n", type=positive_int, default=DEFAULT_SLOTS, help=f"slots to simulate (default {DEFAULT_SLOTS})")
    p.add_argument("--seed", type=nonneg_int, help="master seed (default: the scenario's seed)")
    p.add_argument("--predictor", choices=predictor_names(), help="traffic predictor feeding the policy's `prob`")
    p.add_argument("--out", "-o", required=True, help="output .gif path")
    p.add_argument("--fps", type=positive_int, default=8, help="frames per second (default 8)")
    p.add_argument("--every", type=positive_int, default=1, help="draw every K-th slot (default 1)")
    p.add_argument("--dpi", type=positive_int, default=80, help="resolution (default 80)")
    p.add_argument("--trail", type=nonneg_int, default=8, help="slots of trail behind each UAV (default 8)")
    p.add_argument("--no-progress", action="store_true", help="never draw a progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(func=cmd_animate)


def cmd_animate(args) -> int:
    from analysis.animation import RunFrames, frame_slots, write_gif
    from analysis.experiment import run_once
    from desim_cli.run_cmds import _resolve

    out = out_file(args.out, ".gif")
    sc, slots, seed = _resolve(args)
    n_frames = len(frame_slots(slots, args.every))  # refuse an absurd GIF before simulating
    with slot_progress(slots + n_frames, f"animate {args.policy}", enabled=not args.no_progress) as cb:
        rec, summary = run_once(sc, args.policy, slots, seed, full=True, progress=cb, predictor=args.predictor)
        frames = RunFrames.from_record(rec)
        drawn = (lambda i, n: cb(slots + i)) if cb else None
        try:
            path = write_gif(frames, out, fps=args.fps, every=args.every, dpi=args.dpi, trail=args.trail, progress=drawn)
        except OSError as exc:
            raise DesimError(f"cannot write {args.out!r}: {exc.strerror}; choose a writable path") from None
    if args.json:
        from desim_cli.output import print_json

        print_json({"path": str(path), "frames": n_frames, "slots": slots, "ergodic_age": summary["ergodic_age"]})
    else:
        print(f"wrote {path} ({n_frames} frames of {slots} slots; ergodic age {summary['ergodic_age']:.2f})")
    return 0
