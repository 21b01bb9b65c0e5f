"""``desim-uav simulate``, ``trace`` and ``compare``."""

from __future__ import annotations

import csv
import io
import json

from desim_cli.args import nonneg_int, policy_list, positive_int
from desim_cli.output import print_comparison, print_json, print_summary
from desim_cli.paths import out_file, out_folder
from desim_cli.progress import slot_progress
from desim_uav.atomic import atomic_write_text
from desim_uav.errors import DesimError
from desim_uav.prediction import predictor_names
from desim_uav.scenario import load_scenario


def _common(p, policy: bool = True) -> None:
    p.add_argument("--scenario", "-s", required=True, help="preset name or path to a .toml file")
    if policy:
        p.add_argument(
            "--policy", "-p", required=True,
            help="policy name (see `desim-uav policies`), optionally with a predictor (greedy@bayes), "
            "a trained run folder, or sb3:MODEL.zip (a Stable-Baselines3 model of the Gymnasium env)",
        )
    p.add_argument("--slots", "-n", type=positive_int, help="slots to simulate (default: the scenario's sim.slots)")
    p.add_argument("--seed", type=nonneg_int, help="master seed (default: the scenario's seed)")
    p.add_argument(
        "--predictor",
        choices=predictor_names(),
        help="traffic predictor feeding the policy's `prob` (default: the policy's own, e.g. fa for greedy "
        "and the training predictor for a run folder, else the scenario's observation.predictor)",
    )
    p.add_argument("--no-progress", action="store_true", help="never draw a progress bar")


def add_parsers(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="run one policy on one scenario and print its metrics",
        description="Run a policy on a scenario. With --replications R > 1 the metrics are means "
        "over seeds seed..seed+R-1, with per-replication values and 95% t-intervals.",
    )
    _common(p)
    p.add_argument("--replications", "-r", type=positive_int, default=1, help="independent replications (default 1)")
    p.add_argument("--warmup", type=nonneg_int, help="slots dropped before metrics (default: sim.warmup)")
    p.add_argument("--json", action="store_true", help="print one JSON object (same seed, same bytes)")
    p.set_defaults(func=cmd_simulate)

    t = sub.add_parser(
        "trace",
        help="write the per-slot trace of one run to a .npz file",
        description="Write S, W, A, served, uav_xy, battery, tx_power_w, device_xy, eps_on, eps_off "
        "and activation of one run (the format: docs/FORMATS.md).",
    )
    _common(t)
    t.add_argument("--out", "-o", required=True, help="output .npz path")
    t.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    t.set_defaults(func=cmd_trace)

    c = sub.add_parser(
        "compare",
        help="compare policies on one scenario with confidence intervals, table + plot",
        description="Run each policy with the same seeds (common random numbers) and print a table "
        "of mean ± 95% CI half-width; write compare.png, compare.pdf, compare.csv and compare.json to --out.",
    )
    _common(c, policy=False)
    c.add_argument(
        "--policies", required=True, type=policy_list, help="comma-separated policies, each optionally name@predictor, e.g. random,tdma,greedy@fa,genie; "
        "RUN_A+RUN_B+RUN_C is one learned policy trained with several seeds (its interval is over them)"
    )
    c.add_argument("--replications", "-r", type=positive_int, default=5, help="replications per policy (default 5)")
    c.add_argument("--warmup", type=nonneg_int, help="slots dropped before metrics (default: sim.warmup)")
    c.add_argument("--out", "-o", default=None, help="output folder (default out/compare-<scenario>)")
    c.add_argument("--json", action="store_true", help="print the results as JSON instead of a table")
    c.set_defaults(func=cmd_compare)


def _resolve(args):
    from desim_uav.prediction import make_predictor
    from policies.registry import parse_policy_spec, resolve_policy

    sc = load_scenario(args.scenario)
    for spec in getattr(args, "policies", None) or [args.policy]:
        if FAMILY in spec:
            family(spec)
            continue
        name, pred = parse_policy_spec(spec)
        resolve_policy(spec, getattr(args, "predictor", None))  # fail fast: an unknown name, two predictors
        if pred is not None and pred not in predictor_names():
            make_predictor(pred)  # raises the one-line error
    slots = args.slots or sc.sim.slots
    seed = sc.seed if args.seed is None else args.seed
    warmup = getattr(args, "warmup", None)
    if warmup is not None and warmup >= slots:
        raise DesimError(f"--warmup {warmup} must be smaller than --slots ({slots})")
    return sc, slots, seed


#: joins the run folders of one learned policy trained with several seeds: ``compare --policies A+B+C``
FAMILY = "+"


def family(spec: str) -> list[tuple[str, int]]:
    """The (run folder, training seed) pairs of ``RUN_A+RUN_B+...``: one learned policy over its training seeds."""
    from policies.dqn.agent import is_run_dir, run_config

    parts = [p for p in spec.split(FAMILY)]
    bad = [p for p in parts if not p or not is_run_dir(p)]
    if bad:
        raise DesimError(f"--policies {spec!r}: {bad[0]!r} is not a trained run folder; '+' joins the run folders "
                         "of one policy trained with several seeds (e.g. a sweep's agents/<id> folders)")
    seeds = [int(run_config(p).get("seed", i)) for i, p in enumerate(parts)]
    if len(set(seeds)) != len(seeds):
        raise DesimError(f"--policies {spec!r}: two folders were trained with the same seed; join different seeds")
    return list(zip(parts, seeds, strict=True))


def evaluate_policy(sc, spec: str, slots: int, seed: int, replications: int, progress=None, **kw) -> dict:
    """``run_replications`` for one policy, or for a family ``RUN_A+RUN_B`` (:func:`family`): each folder on the
    same seeds, summarised with the training seed as the unit (:func:`analysis.confidence.nested`)."""
    from analysis.confidence import nested
    from analysis.experiment import run_replications

    if FAMILY not in spec:
        return run_replications(sc, spec, slots, seed, replications, progress=progress, **kw)
    members = family(spec)
    results = []
    for i, (folder, _) in enumerate(members):
        cb = (lambda k, base=i * slots * replications: progress(base + k)) if progress else None
        results.append(run_replications(sc, folder, slots, seed, replications, progress=cb, **kw))
    label = f"drl@{results[0]['predictor']} seeds " + ",".join(str(s) for _, s in members)  # short, for tables and plots
    return {**nested(results, [s for _, s in members]), "policy": label, "members": [f for f, _ in members]}


def cmd_simulate(args) -> int:
    from analysis.experiment import run_replications

    sc, slots, seed = _resolve(args)
    total = slots * args.replications
    with slot_progress(total, f"{args.policy}", enabled=not args.no_progress) as cb:
        res = run_replications(
            sc, args.policy, slots, seed, args.replications, progress=cb, warmup=args.warmup, predictor=args.predictor
        )
    if args.json:
        print_json(res)
    else:
        print_summary(res)
    return 0


def cmd_trace(args) -> int:
    from analysis.experiment import run_once

    out = out_file(args.out, ".npz")
    sc, slots, seed = _resolve(args)
    with slot_progress(slots, f"{args.policy}", enabled=not args.no_progress) as cb:
        rec, _ = run_once(sc, args.policy, slots, seed, full=True, progress=cb, predictor=args.predictor)
    try:
        path = rec.write_trace(out)
    except OSError as exc:
        raise DesimError(f"cannot write {args.out!r}: {exc.strerror}; choose a writable path") from None
    if args.json:
        print_json({"path": str(path), "slots": slots, "seed": seed, "devices": rec.n_devices, "uavs": rec.n_uavs,
                    "events": rec.n_events, "policy": rec.meta["policy"], "predictor": rec.meta["predictor"]})
    else:
        print(f"wrote {path} ({slots} slots, D={rec.n_devices}, U={rec.n_uavs}, K={rec.n_events})")
    return 0


def cmd_compare(args) -> int:
    from analysis.plots import compare_figure, save_figure
    from desim_cli.output import _clean

    sc, slots, seed = _resolve(args)
    out = out_folder(args.out or f"out/compare-{sc.name}")
    results = []
    sizes = [len(p.split(FAMILY)) if FAMILY in p else 1 for p in args.policies]
    total = slots * args.replications * sum(sizes)
    with slot_progress(total, "compare", enabled=not args.no_progress) as cb:
        for i, name in enumerate(args.policies):
            base = sum(sizes[:i]) * slots * args.replications
            pcb = (lambda k, base=base: cb(base + k)) if cb else None
            results.append(
                evaluate_policy(
                    sc, name, slots, seed, args.replications, progress=pcb, keep_series="first",
                    warmup=args.warmup, predictor=args.predictor,
                )
            )
    from analysis.confidence import paired_differences

    paired_differences(results, ("ergodic_age", "ergodic_power_w", "accumulative_regret", "mean_reward"))
    title = f"{sc.name}: {slots} slots x {args.replications} replications (seeds {seed}..{seed + args.replications - 1})"
    save_figure(compare_figure(results, title), out / "compare")
    buf = io.StringIO()
    keys = ["policy", "ergodic_age", "ergodic_power_w", "accumulative_regret", "mean_reward",
            "deliveries", "delivery_ratio", "recharge_trips", "energy_j"]
    w = csv.writer(buf)
    paired_keys = ("ergodic_age", "ergodic_power_w", "accumulative_regret", "mean_reward")
    w.writerow(
        keys
        + [f"{k}_ci95_half" for k in keys[1:]]
        + [f"{k}_paired_diff{s}" for k in paired_keys for s in ("", "_low", "_high")]
    )
    for r in results:
        pd = r.get("paired", {})
        w.writerow(
            [r[k] for k in keys]
            + [r.get("ci95", {}).get(k, {}).get("half_width", 0.0) for k in keys[1:]]
            + [pd.get(k, {}).get(s, "") for k in paired_keys for s in ("mean", "low", "high")]
        )
    atomic_write_text(out / "compare.csv", buf.getvalue())
    atomic_write_text(out / "compare.json", json.dumps(_clean(results), indent=2, sort_keys=True) + "\n")
    if args.json:
        print_json(results)
    else:
        print_comparison(results, title)
        print(f"wrote {out / 'compare.png'}, {out / 'compare.pdf'}, {out / 'compare.csv'}, {out / 'compare.json'}")
    return 0
