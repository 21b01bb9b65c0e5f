"""``desim-uav figures``: regenerate the paper's figures and tables (``paper_figures``) at one profile."""

from __future__ import annotations

import argparse
import sys
import time

from desim_cli.args import positive_int
from desim_cli.paths import out_folder


def _names(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"expected comma-separated figure names, got {text!r}")
    return names


def add_parser(sub) -> None:
    from paper_figures import FIGURES
    from paper_figures.profiles import PROFILES, describe

    f = sub.add_parser(
        "figures",
        help="regenerate the paper's figures and tables (Figs. 4a, 4b, 8a-c, 9a-c, Tables II, III)",
        description="Run the paper_figures scripts at a profile. Each writes its data (CSV/npz/JSON) and "
        "its images (PNG + PDF) to --out, named after the figure (fig8a.png, table2.md, ...). Trained DQN "
        "agents are cached in OUT/agents and evaluations in OUT/evals: a rerun reuses them, and an "
        "interrupted run resumes from the agents' last checkpoints. Every agent the figures need (one per "
        "setting and training seed) is trained first, through the scheduler of `desim-uav sweep` (--jobs N, "
        "--backend ray), into OUT/agents/<id>/, and so is every evaluation of Figs. 8 and 9 (into OUT/evals).\n\nprofiles (estimated times from "
        "measured per-step costs; `smoke` takes seconds):\n  "
        + "\n  ".join(describe(p) for p in PROFILES.values())
        + "\n\nsmoke only exercises the code; quick is what docs/REPRODUCTION.md shows (with the quick run's "
        "measured wall time); paper is Table I's scale (50 000 episodes per agent) and is meant for a "
        "long-running machine.\n\n--check OUT judges the paper's claims (paper_figures/claims.py) on the "
        "summaries a run wrote into OUT and prints one row per claim: claim, paper, ours, verdict (holds, "
        "fails or n/a, with the reason); it exits 1 when a claim docs/REPRODUCTION.md says holds fails.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    f.add_argument("--profile", choices=tuple(PROFILES), default="quick", help="smoke, quick or paper (default quick)")
    where = f.add_mutually_exclusive_group(required=True)
    where.add_argument("--out", "-o", help="output folder")
    where.add_argument("--check", metavar="OUT", default=None,
                       help="run nothing: judge the paper's claims on OUT's summaries; exit 1 if one expected to hold fails")
    f.add_argument("--learner", choices=("central", "independent", "vdn"), default="central",
                   help="who learns the DRL agents: central (default, the paper's: one DQN deciding for the UAVs in "
                        "turn), or every UAV its own agent, independent DQN or vdn (docs/MODEL.md#learners); the "
                        "agents of each are cached apart")
    f.add_argument("--scenario", "-s", default=None,
                   help="preset or .toml file of Figs. 8, 9 and Tables II, III (default: the profile's, paper); "
                   "e.g. paper-slow")
    f.add_argument("--only", type=_names, default=None,
                   help=f"comma-separated subset of {','.join(FIGURES)} (default: all)")
    f.add_argument("--jobs", "-j", type=positive_int, default=1,
                   help="train the agents and run Figs. 8 and 9's evaluations on N worker processes, or N local Ray "
                   "CPUs (default 1: in this process); the scripts then read them from OUT")
    f.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="where the agents train: a local process pool (default) or Ray tasks, as `desim-uav sweep`")
    f.add_argument("--address", help="Ray cluster address (ray.init(address=...)); needs --backend ray")
    f.add_argument("--no-progress", action="store_true", help="never draw progress bars")
    f.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    f.set_defaults(func=cmd_figures)


def cmd_figures(args) -> int:

    from desim_uav.errors import DesimError
    from paper_figures import check_names, run_all
    from paper_figures.profiles import get_profile
    from paper_figures.runner import progress_bars

    if args.check is not None:
        return check(args.check)
    if args.only:
        check_names(args.only)  # fail before any work
    profile = get_profile(args.profile)
    if args.learner != "central":
        from dataclasses import replace

        profile = replace(profile, learner=args.learner)
    if args.scenario is not None:
        from dataclasses import replace

        from desim_uav.scenario import load_scenario

        load_scenario(args.scenario)  # a bad name or file fails here, in one line
        profile = replace(profile, scenario=args.scenario)
    out_folder(args.out)
    from analysis.sweep.backends import make_backend

    if args.address and args.backend != "ray":
        raise DesimError("--address needs --backend ray")
    t0 = time.perf_counter()
    backend = make_backend(args.backend, args.jobs, args.address)
    with progress_bars(not args.no_progress) as cb:
        written = run_all(profile, args.out, args.only, progress=cb, backend=backend)
    seconds = time.perf_counter() - t0
    if args.json:
        from desim_cli.output import print_json

        print_json({"profile": profile.name, "out": args.out, "seconds": seconds,
                    "files": {name: [str(f) for f in files] for name, files in written.items()}})
    else:
        for name, files in written.items():
            for f in files:
                print(f"{name}\t{f}")
    print(f"figures: {sum(map(len, written.values()))} files, profile {profile.name}, {seconds:.0f} s", file=sys.stderr)
    return 0


def check(out: str) -> int:
    """``--check OUT``: the verdict table on stdout; 1 when a claim expected to hold fails."""
    from pathlib import Path

    from paper_figures.report import check as verdicts
    from paper_figures.report import load, need

    summaries = load(Path(out))
    need(Path(out), summaries)
    text, rc = verdicts(summaries)
    print(text)
    return rc
