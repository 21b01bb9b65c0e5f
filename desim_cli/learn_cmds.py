"""``desim-uav train`` and ``desim-uav evaluate``: the DQN of Sec. V."""

from __future__ import annotations

import sys

from desim_cli.args import nonneg_int, positive_int
from desim_cli.paths import out_folder
from desim_uav.errors import DesimError
from desim_uav.prediction import predictor_names


def add_parsers(sub) -> None:
    from policies.dqn.config import RECIPES  # plain dicts, no torch

    t = sub.add_parser(
        "train",
        help="train a DQN (FA-, Bayes-, LSTM- or genie-DRL); resumable",
        description="Train the paper's DQN on a scenario. Writes checkpoint.pt (everything a resume needs), policy.pt (the weights a policy loads), log.csv, scenario.toml and "
        "config.json to --out. Re-running the same command with the same --out resumes from the last "
        "checkpoint (taken at an episode end after every 10% of the steps, and at the end).",
    )
    t.add_argument("--scenario", "-s", required=True, help="preset name or .toml file")
    t.add_argument("--predictor", default="fa", choices=predictor_names(),
                   help="traffic predictor in the state (default fa: FA-DRL)")
    t.add_argument("--steps", type=positive_int, default=40_000, help="environment steps (one UAV decision each; default 40000)")
    t.add_argument("--seed", type=nonneg_int, default=0, help="seed (network, exploration, replay, environment)")
    t.add_argument("--recipe", choices=tuple(RECIPES), default="tuned",
                   help="starting settings: tuned (default) = rewards scaled by 0.01, gamma 0.9 per slot, the "
                   "per-device network with post-move distances and Q split into one part per term of the reward, "
                   "linear epsilon over the first 30%% of the steps, MSE, an update every 8 steps on 128 "
                   "transitions with the learning rate falling linearly from 0.0024 to 0, acting with the best of held-out "
                   "evaluations every 5000 steps: what learns on our model (docs/MODEL.md#recipes, #move-features, #selected-weights, "
                   "#reward-decomposition, #lr-schedule); table1 = the paper's Table I settings, literally; dqfd = tuned plus 20k steps of "
                   "greedy-AoI demonstrations (DQfD, not the paper's method) and shaping "
                   "(docs/MODEL.md#demonstrations). Flags and --set override any of them")
    t.add_argument("--horizon", type=positive_int, default=None, help="slots per training episode (default 200)")
    t.add_argument("--reward-scale", type=float, default=None, help="multiply rewards in the TD targets (tuned: 0.01, table1: 1)")
    t.add_argument("--out", "-o", required=True, help="run folder")
    t.add_argument("--set", metavar="PATH=VALUE", action="append", default=[], dest="settings",
                   help="any other DQN setting by its path, repeatable: e.g. --set update.learning_rate=1e-3 "
                   "--set update.train_frequency=1 --set network.kind=mlp --set network.hidden=64,128,128,64 "
                   "--set eval=none (groups: update, network, exploration, demo, eval; see policies/dqn/config.py)")
    t.add_argument("--tensorboard", metavar="DIR", default=None,
                   help="also write the log's scalars as TensorBoard events to DIR (needs: pip install tensorboard)")
    t.add_argument("--no-progress", action="store_true", help="never draw a progress bar")
    t.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    t.set_defaults(func=cmd_train)

    u = sub.add_parser(
        "tune",
        help="choose the reward weights (zeta1, zeta2): Algorithm 3's outer DQN and a plain grid search",
        description="Train one inner DQN per (zeta1, zeta2) on the grid, score each with eq. (reward_function_2) "
        "r = -A*R*P, and report the grid search's best pair beside the outer DQN's choice. Writes tune.json "
        "and the inner runs (reused on a rerun) to --out.",
    )
    u.add_argument("--scenario", "-s", required=True, help="preset name or .toml file")
    u.add_argument("--predictor", default="fa", choices=predictor_names(),
                   help="traffic predictor of the inner DQNs' states (default fa, as train's)")
    u.add_argument("--grid", default="0,25,100x0,500,1000", help="zeta1 values x zeta2 values (default 0,25,100x0,500,1000)")
    u.add_argument("--steps", type=positive_int, default=4000, help="training steps per inner DQN (default 4000)")
    u.add_argument("--episodes", "-e", type=positive_int, default=30, help="outer DQN episodes (arm pulls)")
    u.add_argument("--eval-slots", type=positive_int, default=500, help="slots per evaluation")
    u.add_argument("--seed", type=nonneg_int, default=0,
                   help="seed of the inner trainings, the evaluations and the outer DQN (default 0)")
    u.add_argument("--recipe", choices=tuple(RECIPES), default="tuned",
                   help="settings of the inner DQNs, as in `train --recipe` (default tuned)")
    u.add_argument("--out", "-o", required=True, help="output folder")
    u.add_argument("--json", action="store_true", help="print tune.json")
    u.add_argument("--no-progress", action="store_true", help="never draw a progress bar")
    u.set_defaults(func=cmd_tune)

    e = sub.add_parser(
        "evaluate",
        help="evaluate a trained run folder: ergodic metrics over replications",
        description="Run the trained policy greedily for R replications (seeds seed..seed+R-1) with the "
        "predictor it was trained with, and print mean metrics with 95% CIs. The defaults are compare's: "
        "`evaluate RUN` prints the numbers of `compare --policies RUN` on the same scenario.",
    )
    e.add_argument("run_dir", help="a folder written by `desim-uav train`")
    e.add_argument("--scenario", "-s", default=None, help="scenario (default: the one it was trained on)")
    e.add_argument("--replications", "-r", type=positive_int, default=5, help="replications (default 5)")
    e.add_argument("--slots", "-n", type=positive_int, default=None, help="slots per replication (default: the scenario's sim.slots)")
    e.add_argument("--seed", type=nonneg_int, default=None, help="first evaluation seed (default: the scenario's seed)")
    e.add_argument("--warmup", type=nonneg_int, help="slots dropped before metrics (default: sim.warmup)")
    e.add_argument("--predictor", choices=predictor_names(),
                   help="traffic predictor feeding the policy (default: the one it was trained with)")
    e.add_argument("--no-progress", action="store_true", help="never draw a progress bar")
    e.add_argument("--weights", choices=("auto", "best", "last"), default="auto",
                   help="which weights act: 'best' (best.pt, from training with held-out selection, eval.every), 'last', "
                   "or 'auto' (best.pt where the run has one, else the last; the same rule as --policy RUN_DIR)")
    e.add_argument("--json", action="store_true", help="print JSON")
    e.set_defaults(func=cmd_evaluate)


def cmd_train(args) -> int:
    from desim_cli.progress import slot_progress
    from policies.dqn.config import DqnConfig, parse_settings

    out_folder(args.out)
    flags = {"horizon": args.horizon, "update.reward_scale": args.reward_scale}
    cfg = DqnConfig.from_settings(args.recipe, {
        "total_timesteps": args.steps, "seed": args.seed, **{k: v for k, v in flags.items() if v is not None},
        **parse_settings(args.settings),
    })
    from policies.dqn.train import train  # torch: imported once the settings are known to be good

    with slot_progress(args.steps, "train", enabled=not args.no_progress) as cb:
        res = train(args.scenario, args.predictor, cfg, args.out, progress=(lambda s, n: cb(s)) if cb else None,
                    tensorboard=args.tensorboard)
    how = f"resumed at step {res.resumed_from}" if res.resumed_from else "from scratch"
    print(f"trained {res.steps} steps, {res.episodes} episodes ({how}) into {res.run_dir}", file=sys.stderr)
    if args.json:
        from desim_cli.output import print_json

        print_json({"run_dir": str(res.run_dir), "steps": res.steps, "episodes": res.episodes,
                    "resumed_from": res.resumed_from, "predictor": args.predictor, "config": cfg.to_dict()})
    return 0


def cmd_evaluate(args) -> int:
    from pathlib import Path

    from analysis.experiment import run_replications
    from desim_cli.output import print_json, print_summary
    from desim_cli.progress import slot_progress
    from desim_uav.scenario import load_scenario
    from policies.dqn.agent import DqnPolicy, is_run_dir

    if not is_run_dir(args.run_dir):
        raise DesimError(f"{args.run_dir}: not a trained run folder (no checkpoint.pt); train one with `desim-uav train`")
    sc = load_scenario(args.scenario or str(Path(args.run_dir) / "scenario.toml"))
    slots = args.slots or sc.sim.slots
    seed = sc.seed if args.seed is None else args.seed
    if args.warmup is not None and args.warmup >= slots:
        raise DesimError(f"--warmup {args.warmup} must be smaller than --slots ({slots})")
    policy = DqnPolicy.load(args.run_dir, weights=args.weights)
    with slot_progress(slots * args.replications, "evaluate", enabled=not args.no_progress) as cb:
        res = run_replications(sc, policy, slots, seed, args.replications, progress=cb, warmup=args.warmup,
                               predictor=args.predictor)
    if args.json:
        print_json(res)
    else:
        print_summary(res)
    return 0


def cmd_tune(args) -> int:
    from desim_cli.output import print_json
    from desim_cli.progress import slot_progress
    from policies.dqn.tune import parse_grid, tune

    grid = parse_grid(args.grid)
    out_folder(args.out)
    with slot_progress(len(grid) + args.episodes, "tune", enabled=not args.no_progress) as cb:
        res = tune(args.scenario, args.predictor, grid, args.out, inner_steps=args.steps, episodes=args.episodes,
                   eval_slots=args.eval_slots, seed=args.seed, progress=(lambda i, n: cb(i)) if cb else None,
                   recipe=args.recipe)
    if args.json:
        print_json(res.as_dict())
    else:
        print("zeta1  zeta2   r_DQN = -A R P   A_e     R_c    P_e (nW)")
        for m in res.metrics:
            print(f"{m['zeta1']:5g} {m['zeta2']:6g} {m['r_dqn']:14.4g} {m['ergodic_age']:6.2f} "
                  f"{m['accumulative_regret']:6d} {m['ergodic_power_w'] * 1e9:9.4f}")
        agree = res.as_dict()["agree"]
        print(f"grid search: {res.grid_choice}; outer DQN (Algorithm 3): {res.outer_choice}"
              f" ({'agree, up to ties' if agree else 'differ'})")
    return 0
