"""Testing latency: wall time of one 100-slot test episode of a trained DQN (FA-DRL, LSTM-DRL, ...).

    python benchmarks/bench_latency.py [--episodes 30] [--predictors fa,lstm] [--recipes table1,tuned] [--profile]

A short training (``--train-steps``, default 2 000: the weights' values do not
change the cost) gives a run folder per predictor; then each test episode is
``simulate(world, policy, slots=100, predictor=...)`` with the world built
once, the policy and the predictor reset per episode (the LSTM is trained once
per traffic model and cached, as in every simulation). Reports the median and
the 90th percentile over ``--episodes`` episodes, and the share of the time
spent in the policy's decisions. The paper (Table II, V100 GPU): FA-DRL 15 ms,
LSTM-DRL 200 ms per test episode. Targets here: 5 ms and 20 ms.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import tempfile
import time

import torch


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--slots", type=int, default=100)
    ap.add_argument("--predictors", default="fa,lstm")
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--train-steps", type=int, default=2000)
    ap.add_argument("--recipes", default="table1", help="comma-separated train recipes to time, e.g. table1,tuned")
    ap.add_argument("--profile", action="store_true", help="print a cProfile of the episodes")
    args = ap.parse_args()
    torch.set_num_threads(1)

    from desim_uav.scenario import load_scenario
    from desim_uav.simulation import simulate
    from desim_uav.world import build_world
    from policies.dqn.agent import DqnPolicy
    from policies.dqn.config import DqnConfig
    from policies.dqn.train import train

    sc = load_scenario(args.scenario)
    world = build_world(sc)
    print(f"| variant | recipe | median ms per {args.slots}-slot episode | p90 ms | decisions' share |")
    print("| --- | --- | ---: | ---: | ---: |")
    for pred, recipe in [(p, r) for r in args.recipes.split(",") for p in args.predictors.split(",")]:
        run = tempfile.mkdtemp(prefix=f"lat-{pred}-")
        cfg = DqnConfig.from_recipe(recipe, total_timesteps=args.train_steps, horizon=200, update={"learning_starts": 500})
        train(sc, pred, cfg, run)
        policy = DqnPolicy.load(run)
        simulate(world, policy, args.slots, predictor=pred)  # warm: LSTM training, imports, caches
        inner = [0.0]
        predict = policy._predict

        def timed(obs, det, predict=predict, inner=inner):
            t0 = time.perf_counter()
            out = predict(obs, det)
            inner[0] += time.perf_counter() - t0
            return out

        policy._predict = timed
        prof = cProfile.Profile() if args.profile else None
        times = []
        for _ in range(args.episodes):
            if prof:
                prof.enable()
            t0 = time.perf_counter()
            simulate(world, policy, args.slots, predictor=pred)
            times.append(time.perf_counter() - t0)
            if prof:
                prof.disable()
        times.sort()
        med = statistics.median(times) * 1e3
        p90 = times[int(0.9 * (len(times) - 1))] * 1e3
        print(f"| {pred.upper()}-DRL | {recipe} | {med:.2f} | {p90:.2f} | {inner[0] / sum(times):.0%} |")
        if prof:
            pstats.Stats(prof).sort_stats("tottime").print_stats(25)


if __name__ == "__main__":
    main()
