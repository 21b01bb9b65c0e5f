"""``desim-uav sweep``: run a spec's Cartesian product into a results store; ``status``; ``plot``."""

from __future__ import annotations

import argparse
import sys

from desim_cli.args import Parser, nonneg_int, positive_int
from desim_cli.paths import out_folder

DESCRIPTION = """\
Three subcommands:

  desim-uav sweep run SPEC.toml --out DIR [--jobs N] [--backend local|ray] [--address ADDR]
                  [--force] [--retries N]
      run every (scenario variant, policy, seed) of the spec; rerun the same
      command to resume (finished runs are skipped). `run` may be left out:
      `desim-uav sweep SPEC.toml --out DIR` is the same command.
  desim-uav sweep status DIR [--json]      done, failed (with each error) and pending runs;
                                           agents trained, training (latest held-out score), to do
  desim-uav sweep plot DIR [--metric M,..] [--out PLOTS]
      each metric against each varied key -> DIR/plots/*.png and .pdf; a learned
      policy's band is over its training seeds (the unit), a baseline's over seeds

(A spec file named `run`, `status` or `plot` is given as ./status.)

The spec (TOML):

  scenario = "paper"                  # a preset, or a .toml path relative to the spec
  policies = ["random", "greedy", "drl@fa"]   # anything `simulate --policy` takes, run
                                      # folders too; drl@P: an agent trained per point
  seeds = [0, 1, 2]
  slots = 2000
  warmup = 0                          # optional; default the scenario's sim.warmup
  [vary]                              # optional; the sweep runs the Cartesian product
  "devices.count" = [10, 20, 40]
  "uav.count" = [1, 2]
  [train]                             # optional; how the drl@P agents train
  recipe = "tuned"                    # default: `desim-uav train`'s
  steps = 20000                       # per agent (default 40000)
  seeds = [0, 1]                      # training seeds: one agent per seed and point
  update.learning_rate = 1e-3         # any other DQN setting by its path, as `train --set`

A drl@P agent is trained on each resolved scenario with predictor P, once per
training seed, into DIR/agents/<id>/ (a `desim-uav train` run folder): trained
once, resumed from its last checkpoint after an interrupt; its runs start as
soon as it is trained. results.csv gives each run's train_seed and agent_id.

Each run equals `desim-uav simulate --scenario S' --policy P --seed X --slots N
--json` for the resolved scenario S'. DIR holds manifest.json (spec, its hash,
versions), runs/<id>.npz (summary and per-slot series, one per finished run),
runs/<id>.error.json (a run that raised) and results.csv (one row per finished
run; identical bytes whichever backend ran it; docs/FORMATS.md). A changed spec
is refused unless --force: runs both specs share are kept, the rest go to DIR/stale/.
Exit codes: 0 all runs done, 1 some runs failed, 2 bad input, 130 Ctrl+C, 143 SIGTERM
(an interrupt at any moment leaves a DIR that the same command resumes).

examples:
  desim-uav sweep scenarios/sweep_small.toml --out out/sweep --jobs 2
  desim-uav sweep scenarios/sweep_learned.toml --out out/learned --jobs 2   # drl@fa beside the baselines
  desim-uav sweep run scenarios/sweep_small.toml --out out/sweep --backend ray
  desim-uav sweep status out/sweep
  desim-uav sweep plot out/sweep --metric ergodic_age,accumulative_regret
"""

SUBCOMMANDS = ("run", "status", "plot")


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
    modes = p.add_subparsers(dest="sweep_command", metavar="run|status|plot", required=True, parser_class=Parser)
    r = modes.add_parser("run", help="run (or resume) a spec into a sweep folder",
                         description="Run every (scenario variant, policy, seed) of SPEC into DIR; rerun to resume.")
    r.add_argument("spec", metavar="SPEC.toml", help="the sweep spec")
    r.add_argument("--out", "-o", required=True, metavar="DIR", help="the sweep folder (rerun with the same DIR to resume)")
    r.add_argument("--jobs", "-j", type=positive_int, default=1, help="worker processes or local Ray CPUs (default 1: in this process)")
    r.add_argument("--backend", choices=("local", "ray"), default="local", help="local process pool (default) or Ray tasks")
    r.add_argument("--address", help="Ray cluster address (ray.init(address=...)); needs --backend ray")
    r.add_argument("--force", action="store_true", help="accept a changed spec: keep shared runs, set the rest aside")
    r.add_argument("--retries", type=nonneg_int, default=1, help="extra attempts for a run that raises, per invocation (default 1)")
    r.add_argument("--no-progress", action="store_true", help="never draw a progress bar")
    r.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    r.set_defaults(func=cmd_run)
    st = modes.add_parser("status", help="done, failed and pending runs of a sweep folder")
    st.add_argument("dir", metavar="DIR", help="the sweep folder")
    st.add_argument("--json", action="store_true", help="print one JSON object")
    st.set_defaults(func=cmd_status)
    pl = modes.add_parser("plot", help="each metric against each varied key, 95%% bands over seeds (PNG and PDF)")
    pl.add_argument("dir", metavar="DIR", help="the sweep folder")
    pl.add_argument("--metric", type=metric_list,
                    help="comma-separated metrics (default ergodic_age,ergodic_power_w,accumulative_regret)")
    pl.add_argument("--out", "-o", metavar="PLOTS", help="where the figures go (default DIR/plots)")
    pl.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    pl.set_defaults(func=cmd_plot)


def with_default_subcommand(argv: list[str]) -> list[str]:
    """``sweep SPEC --out DIR`` is ``sweep run SPEC --out DIR``."""
    if argv[:1] == ["sweep"] and len(argv) > 1 and argv[1] not in (*SUBCOMMANDS, "-h", "--help"):
        return ["sweep", "run", *argv[1:]]
    return argv


def cmd_run(args) -> int:
    from analysis.sweep import SweepInterrupted, open_sweep
    from desim_cli.progress import bars
    from desim_cli.signals import exit_code

    out_folder(args.out)
    sweep, notes = open_sweep(
        args.spec, args.out, backend=args.backend, jobs=args.jobs, address=args.address,
        force=args.force, retries=args.retries,
    )
    for note in notes:
        print(f"desim-uav: {note}", file=sys.stderr)
    try:
        with bars({"train": "train (steps)", "run": "runs"}, enabled=not args.no_progress) as cb:
            if cb and sweep.to_train:
                cb("train", 0, sweep.train_steps)
            if cb:
                cb("run", 0, len(sweep.todo))
            res = sweep.run(cb)
    except SweepInterrupted as exc:
        print(f"desim-uav: {exc}", file=sys.stderr)
        return exit_code()
    csv_path = sweep.store.csv_path
    agents = (f", {res.agents} agents ({res.trained} trained now, {res.train_steps} training steps)"
              if res.agents else "")
    line = (f"sweep: {res.total} runs ({res.skipped} already done){agents}: {res.done} done, {res.failed} failed "
            f"in {res.wall_s:.1f} s; results in {csv_path}")
    if args.json:
        from desim_cli.output import print_json

        print(line, file=sys.stderr)
        print_json({"total": res.total, "skipped": res.skipped, "done": res.done, "failed": res.failed,
                    "agents": res.agents, "trained": res.trained, "train_steps": res.train_steps,
                    "wall_s": res.wall_s, "results": str(csv_path)})
    else:
        print(line)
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

    agents = None
    if st.agents is not None:
        agents = {state: [{**e, **store.agents.progress(e["agent_id"]), "error": _error_line(err)
                           if (err := store.agents.error(e["agent_id"])) else None} for e in entries]
                  for state, entries in st.agents.items()}
    if args.json:
        doc = {
            "total": st.total,
            "done": len(st.done),
            "pending": len(st.pending),
            "failed": [{**e, "attempts": err.get("attempts"), "error": _error_line(err)} for e, err in st.failed],
        }
        if agents is not None:
            doc["agents"] = agents
        print_json(doc)
        return 0
    print(f"sweep {args.dir}: {st.total} runs: {len(st.done)} done, {len(st.failed)} failed, {len(st.pending)} pending")
    if agents is not None:
        print(f"agents: {len(agents['trained'])} trained, {len(agents['training'])} training, "
              f"{len(agents['to do'])} to do")
        for state in ("training", "to do"):
            for a in agents[state]:
                vary = " ".join(f"{k}={v}" for k, v in a["vary"].items())
                score = a["held_out"]
                held = f", held-out {score.get('score', score)}" if isinstance(score, dict) else ""
                err = f"; failed: {a['error']}" if a["error"] else ""
                print(f"  {state} {a['agent_id']} {a['policy']} train_seed={a['train_seed']}"
                      + (f" {vary}" if vary else "") + f": step {a['step']} of {a['steps']}{held}{err}")
    for e, err in st.failed:
        print(f"  failed {labels(e)} ({err.get('attempts')} attempts): {_error_line(err)}")
    return 0


def cmd_plot(args) -> int:
    from analysis.sweep.plot import DEFAULT_METRICS, plot_sweep

    if args.out:
        out_folder(args.out)
    paths = plot_sweep(args.dir, args.metric or DEFAULT_METRICS, args.out)
    if args.json:
        from desim_cli.output import print_json

        print_json({"files": [str(p) for p in paths]})
        return 0
    for p in paths:
        print(f"wrote {p}")
    return 0
