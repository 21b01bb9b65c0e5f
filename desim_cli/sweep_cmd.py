"""``desim-uav sweep``: run a spec's Cartesian product into a results store; ``status``; ``plot``."""

from __future__ import annotations

import argparse
import sys

from desim_cli.args import nonneg_int, positive_int
from desim_uav.errors import DesimError

DESCRIPTION = """\
Three forms:

  desim-uav sweep SPEC.toml --out DIR [--jobs N] [--backend local|ray] [--address ADDR]
                  [--force] [--retries N]
      run every (scenario variant, policy, seed) of the spec; rerun the same
      command to resume (finished runs are skipped)
  desim-uav sweep status DIR      done, failed (with each error) and pending runs
  desim-uav sweep plot DIR        each metric against each varied key -> DIR/plots/*.png and .pdf

(A spec file named `status` or `plot` is given as ./status.)

The spec (TOML):

  scenario = "paper"                  # a preset, or a .toml path relative to the spec
  policies = ["random", "greedy@fa"]  # anything `simulate --policy` takes, run folders too
  seeds = [0, 1, 2]
  slots = 2000
  warmup = 0                          # optional; default the scenario's sim.warmup
  [vary]                              # optional; the sweep runs the Cartesian product
  "devices.count" = [10, 20, 40]
  "uav.count" = [1, 2]

Each run equals `desim-uav simulate --scenario S' --policy P --seed X --slots N
--json` for the resolved scenario S'. DIR holds manifest.json (spec, its hash,
versions), runs/<id>.npz (summary and per-slot series, one per finished run),
runs/<id>.error.json (a run that raised) and results.csv (one row per finished
run; identical bytes whichever backend ran it). A changed spec is refused
unless --force: runs both specs share are kept, the rest go to DIR/stale/.
Exit codes: 0 all runs done, 1 some runs failed, 2 bad input, 130 interrupted.

examples:
  desim-uav sweep scenarios/sweep_small.toml --out out/sweep --jobs 2
  desim-uav sweep scenarios/sweep_small.toml --out out/sweep --backend ray
  desim-uav sweep status out/sweep
  desim-uav sweep plot out/sweep --metric ergodic_age,accumulative_regret
"""


def metric_list(text: str) -> list[str]:
    names = [m.strip() for m in text.split(",") if m.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"expected comma-separated metric names, got {text!r}")
    return names


def add_parser(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="resumable parameter sweep: scenario keys x policies x seeds, local pool or Ray",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("target", metavar="SPEC.toml|status|plot", help="a sweep spec to run, or status / plot")
    p.add_argument("dir", nargs="?", metavar="DIR", help="the sweep folder (status and plot)")
    p.add_argument("--out", "-o", help="the sweep folder (running); plot: where the PNGs go (default DIR/plots)")
    p.add_argument("--jobs", "-j", type=positive_int, default=1, help="worker processes or local Ray CPUs (default 1: in this process)")
    p.add_argument("--backend", choices=("local", "ray"), default="local", help="local process pool (default) or Ray tasks")
    p.add_argument("--address", help="Ray cluster address (ray.init(address=...)); default: a local Ray instance")
    p.add_argument("--force", action="store_true", help="accept a changed spec: keep shared runs, set the rest aside")
    p.add_argument("--retries", type=nonneg_int, default=1, help="extra attempts for a run that raises, per invocation (default 1)")
    p.add_argument("--metric", type=metric_list, help="plot: comma-separated metrics (default ergodic_age,ergodic_power_w,accumulative_regret)")
    p.add_argument("--json", action="store_true", help="status: print one JSON object")
    p.add_argument("--no-progress", action="store_true", help="never draw a progress bar")
    # the options' defaults, read back from the parser: an option left at its default was not given
    p.set_defaults(func=cmd_sweep, option_defaults={k: p.get_default(k) for m in _MODES.values() for k in m})


#: the options each mode reads; any other given option is an error, not ignored
_MODES = {"run": ("out", "jobs", "backend", "address", "force", "retries", "no_progress"),
          "status": ("json",), "plot": ("out", "metric")}


def _check_options(args, mode: str) -> None:
    stray = [k for k, default in args.option_defaults.items() if k not in _MODES[mode] and getattr(args, k) != default]
    if stray:
        flags = ", ".join("--" + k.replace("_", "-") for k in stray)
        what = "running a spec" if mode == "run" else f"sweep {mode}"
        raise DesimError(f"{flags}: not used by {what}; drop {'it' if len(stray) == 1 else 'them'} "
                         "(see desim-uav sweep --help)")


def cmd_sweep(args) -> int:
    _check_options(args, args.target if args.target in ("status", "plot") else "run")
    if args.target in ("status", "plot"):
        if args.dir is None:
            raise DesimError(f"sweep {args.target} needs the sweep folder: desim-uav sweep {args.target} DIR")
        return cmd_status(args) if args.target == "status" else cmd_plot(args)
    if args.dir is not None:
        raise DesimError(f"unexpected argument {args.dir!r}; give the sweep folder with --out")
    if not args.out:
        raise DesimError("sweep needs --out DIR, the folder of its results (rerun with the same DIR to resume)")
    return cmd_run(args)


def cmd_run(args) -> int:
    from analysis.sweep import SweepInterrupted, open_sweep
    from desim_cli.progress import slot_progress

    sweep, notes = open_sweep(
        args.target, args.out, backend=args.backend, jobs=args.jobs, address=args.address,
        force=args.force, retries=args.retries,
    )
    for note in notes:
        print(f"desim-uav: {note}", file=sys.stderr)
    try:
        with slot_progress(len(sweep.todo), "sweep", enabled=not args.no_progress) as cb:
            res = sweep.run(cb)
    except SweepInterrupted as exc:
        print(f"desim-uav: {exc}", file=sys.stderr)
        return 130
    csv_path = sweep.store.csv_path
    print(
        f"sweep: {res.total} runs ({res.skipped} already done): {res.done} done, {res.failed} failed "
        f"in {res.wall_s:.1f} s; results in {csv_path}"
    )
    if res.failed:
        print(f"desim-uav: {res.failed} runs failed; see `desim-uav sweep status {args.out}`", file=sys.stderr)
        return 1
    return 0


def _error_line(err: dict) -> str:
    return err.get("message") or "unknown error"


def cmd_status(args) -> int:
    from analysis.sweep import SweepStore
    from desim_cli.output import print_json

    store = SweepStore(args.dir)
    st = store.status()

    def labels(e: dict) -> str:
        vary = " ".join(f"{k}={v}" for k, v in e["vary"].items())
        return f"{e['run_id']} {e['policy']} seed={e['seed']}" + (f" {vary}" if vary else "")

    if args.json:
        print_json({
            "total": st.total,
            "done": len(st.done),
            "pending": len(st.pending),
            "failed": [{**e, "attempts": err.get("attempts"), "error": _error_line(err)} for e, err in st.failed],
        })
        return 0
    print(f"sweep {args.dir}: {st.total} runs: {len(st.done)} done, {len(st.failed)} failed, {len(st.pending)} pending")
    for e, err in st.failed:
        print(f"  failed {labels(e)} ({err.get('attempts')} attempts): {_error_line(err)}")
    return 0


def cmd_plot(args) -> int:
    from analysis.sweep.plot import DEFAULT_METRICS, plot_sweep

    paths = plot_sweep(args.dir, args.metric or DEFAULT_METRICS, args.out)
    for p in paths:
        print(f"wrote {p}")
    return 0
