"""genie-DRL against the exact value-iteration optimum on scenarios/mdp_small.toml.

    python benchmarks/dqn_vs_optimum.py [--steps 30000] [--episodes 200] [--recipe tuned] [--out runs/mdp_dqn]

Solves the instance (analysis.mdp), trains the DQN (``--recipe``, default ``tuned``: what
``desim-uav train`` runs) with the same gamma (the instance has one UAV, so per slot is per step), and
prints V*(s0), the DQN's mean discounted return over evaluation episodes with
a 99 % CI, and the gap in percent (the issue asks for <= 5 %).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from analysis import simulate
from analysis.confidence import t_interval
from analysis.mdp import discounted_return, horizon_for, solve
from desim_uav.metrics import series
from desim_uav.scenario import load_scenario
from desim_uav.world import build_world
from policies import make_policy
from policies.dqn.config import DqnConfig
from policies.dqn.train import train

SCENARIO = str(Path(__file__).resolve().parents[1] / "scenarios" / "mdp_small.toml")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=30_000)
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--gamma", type=float, default=0.95)
    ap.add_argument("--recipe", default="tuned", help="DQN recipe (policies/dqn/config.py RECIPES); gamma is --gamma's")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/mdp_dqn")
    args = ap.parse_args()
    sol = solve(SCENARIO, gamma=args.gamma)
    v0 = sol.start_value(tuple(build_world(load_scenario(SCENARIO)).start_cells[0]))
    cfg = DqnConfig.from_recipe(args.recipe, total_timesteps=args.steps, horizon=200, seed=args.seed,
                                update={"gamma": args.gamma})
    train(SCENARIO, "genie", cfg, args.out)
    policy = make_policy(args.out)
    T = horizon_for(args.gamma)
    vals = [
        discounted_return(series(simulate(SCENARIO, policy, slots=T, seed=s, predictor="genie"))["reward"], args.gamma)
        for s in range(args.episodes)
    ]
    ci = t_interval(vals, 0.99)
    print(f"V*(s0) = {v0:.3f}; genie-DRL ({args.recipe}, {args.steps} steps) = {ci.mean:.3f} ± {ci.half_width:.3f}; "
          f"gap {100 * (v0 - ci.mean) / abs(v0):.1f} %")


if __name__ == "__main__":
    main()
