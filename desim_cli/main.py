"""Entry point of ``desim-uav``: exit 0 on success, 2 on bad input (one line, no traceback),
130 on Ctrl+C and 143 on SIGTERM (desim_cli/signals.py: the same clean stop, bounded in time)."""

from __future__ import annotations

import sys
import warnings

from desim_cli import (
    animate_cmd,
    figures_cmd,
    learn_cmds,
    predict_cmd,
    run_cmds,
    scenario_cmd,
    sweep_cmd,
)
from desim_cli.args import Parser, positive_int
from desim_cli.signals import exit_code, leave, stopped, stopping_on_signals
from desim_uav import __version__
from desim_uav.errors import DesimError

DESCRIPTION = """\
Discrete-event simulation of UAV-assisted IoT data collection with Markovian
traffic (Eldeeb, Shehab, Alves). A scenario is a preset name (see
`desim-uav scenario list`) or a TOML file starting with base = "paper".

examples:
  desim-uav scenario show paper
  desim-uav simulate --scenario paper --policy greedy --slots 5000 --json
  desim-uav compare --scenario paper --policies random,tdma,greedy,genie -r 5
  desim-uav trace --scenario paper --policy tdma --slots 1000 --seed 1 --out t.npz
  desim-uav sweep scenarios/sweep_small.toml --out out/sweep --jobs 2
  desim-uav animate --scenario paper --policy greedy@fa --slots 100 --out uav.gif
  desim-uav figures --profile quick --out out/figures
"""

#: what a rerun of an interrupted command picks up (the sweep's own message counts its runs)
RESUMES = {
    "train": "it goes on from the last checkpoint (one every 10 % of the steps)",
    "tune": "finished inner trainings are reused",
    "figures": "trained agents, their checkpoints and finished evaluations are kept",
    "sweep": "finished runs are kept",
}


def build_parser() -> Parser:
    p = Parser(
        prog="desim-uav",
        description=DESCRIPTION,
        formatter_class=__import__("argparse").RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"desim-uav {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=Parser)
    scenario_cmd.add_parser(sub)
    run_cmds.add_parsers(sub)
    predict_cmd.add_parser(sub)
    learn_cmds.add_parsers(sub)
    sweep_cmd.add_parser(sub)
    animate_cmd.add_parser(sub)
    figures_cmd.add_parser(sub)
    pol = sub.add_parser("policies", help="list the policies and the predictor each is fed")
    pol.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    pol.set_defaults(func=cmd_policies)
    b = sub.add_parser(
        "bench",
        help="measure simulation speed (slots/s) against the naive SimPy reference",
        description="Full simulation with metrics; prints slots_per_s and, unless --no-reference, "
        "the naive one-process-per-entity SimPy model's speed and the ratio, measured in the same run.",
    )
    b.add_argument("--scenario", "-s", default="paper", help="preset or .toml (default paper)")
    b.add_argument("--policy", "-p", default="greedy", help="policy name (default greedy)")
    b.add_argument("--slots", "-n", type=positive_int, default=20000, help="slots per timing (default 20000)")
    b.add_argument("--repeats", type=positive_int, default=3, help="timings; the best counts (default 3)")
    b.add_argument("--no-reference", action="store_true", help="skip the naive reference model")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.set_defaults(func=cmd_bench)
    return p


#: the learned families (analysis/sweep/training.py FAMILIES) and what each is
LEARNED_DOCS = {
    "drl": "The paper's DQN, one central learner deciding for the UAVs one after another (trained per sweep point).",
    "drl-ind": "Independent DQN: every UAV decides at once with one shared network fed its own id, on the team reward, "
               "leaving the devices the claims give another UAV to it (docs/MODEL.md#claims).",
    "drl-vdn": "Value decomposition: as drl-ind, trained on the team's Q as the sum of the UAVs' Qs (VDN).",
}


def cmd_policies(args) -> int:
    from policies import policy_names
    from policies.registry import policy_class

    rows = []
    for name in policy_names():
        cls = policy_class(name)
        fed = "true W(t)" if cls.privileged else (cls.predictor or "scenario's")
        rows.append({"policy": name, "fed_by": fed, "doc": ((cls.__doc__ or "").strip().splitlines() or [""])[0]})
    rows += [{"policy": f"{family}@P", "fed_by": "P", "doc": doc} for family, doc in LEARNED_DOCS.items()]
    if args.json:
        from desim_cli.output import print_json

        print_json(rows)
        return 0
    print(f"{'policy':13s} {'fed by':11s} what it does")
    for r in rows:
        print(f"{r['policy']:13s} {r['fed_by']:11s} {r['doc']}")
    print("\nName another predictor with POLICY@PREDICTOR (greedy@bayes) or --predictor; a trained run folder "
          "is fed the predictor it was trained with. FAMILY@P is an agent a sweep trains per point ([train]); "
          "`desim-uav train --set learner=independent|vdn` trains a decentralised one into a run folder.")
    return 0


def cmd_bench(args) -> int:
    from analysis.bench import bench
    from desim_cli.output import print_json
    from policies import make_policy

    make_policy(args.policy)
    res = bench(args.scenario, args.policy, args.slots, repeats=args.repeats, reference=not args.no_reference)
    if args.json:
        print_json(res)
    else:
        line = f"{res['policy']} on {res['scenario']}: {res['slots_per_s']:,.0f} slots/s"
        if res.get("naive_slots_per_s"):
            line += (f"; naive SimPy reference {res['naive_slots_per_s']:,.0f} slots/s; ratio {res['ratio']:.2f}x"
                     f" ({res['ratio_without_policy']:.2f}x without the time inside the policy, "
                     f"{res['policy_us_per_slot']:.1f} us/slot here)")
        print(line)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args, extra = parser.parse_known_args(sweep_cmd.with_default_subcommand(list(sys.argv[1:] if argv is None else argv)))
    except SystemExit as exc:  # --help, --version, or a one-line argument error (exit 2)
        return int(exc.code or 0)
    if extra:  # an option of another command: name the command it was given to
        where = " ".join(["desim-uav", args.command, *filter(None, [getattr(args, "sweep_command", None)])])
        print(f"desim-uav: error: {' '.join(extra)}: not an option of `{where}` (see {where} --help)", file=sys.stderr)
        return 2
    # called without argv, main() is the process's entry point: the watchdog then also bounds the exit
    with stopping_on_signals(outlive=argv is None), warnings.catch_warnings():
        warnings.showwarning = _warn
        code = _run(args)
    if argv is None and stopped():
        leave(code)  # the clean-up is done; the interpreter's teardown (torch's) can take seconds under load
    return code


def _warn(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line on stderr, as errors are."""
    print(f"desim-uav: warning: {message}", file=sys.stderr)


def _run(args) -> int:
    try:
        return int(args.func(args) or 0)
    except DesimError as exc:
        for line in exc.lines():
            print(f"desim-uav: error: {line}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        code = exit_code()
        what = "terminated" if code == 143 else "interrupted"
        hint = RESUMES.get(args.command)
        print(f"desim-uav: {what}" + (f"; rerun the same command to resume: {hint}" if hint else ""), file=sys.stderr)
        return code
    except BrokenPipeError:
        return 0

if __name__ == "__main__":
    sys.exit(main())
