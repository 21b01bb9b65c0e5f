"""Evaluation cost per slot: a trained DQN one replication at a time, the same replications side by side, greedy.

    python benchmarks/bench_eval.py [--scenario paper] [--replications 10] [--slots 2000] [--train-steps 3000]

Trains a short default-recipe run (FA-DRL; its weights do not change the cost), then times, in the same process,
best of 3: its ``--replications`` evaluation runs one after another (``simulate`` per seed) and side by side
(:func:`desim_uav.lockstep.simulate_many`, one forward pass per UAV turn for all of them; the records are the
same, checked here), and greedy fed the same FA on the same seeds. Prints ms per slot and the ratios.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np


def _best(fn, repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--replications", type=int, default=10)
    ap.add_argument("--slots", type=int, default=2000)
    ap.add_argument("--train-steps", type=int, default=3000)
    args = ap.parse_args(argv)

    from analysis import simulate
    from desim_uav.lockstep import simulate_many
    from desim_uav.scenario import load_scenario
    from policies.dqn.agent import DqnPolicy
    from policies.dqn.config import DqnConfig
    from policies.dqn.train import train
    from policies.registry import resolve_policy

    run = tempfile.mkdtemp(prefix="bench-eval-")
    train(args.scenario, "fa", DqnConfig.from_recipe("tuned", total_timesteps=args.train_steps, eval=None), run)
    drl, (greedy, _) = DqnPolicy.load(run), resolve_policy("greedy@fa")
    seeds = list(range(1000, 1000 + args.replications))
    n = args.slots * len(seeds)

    def one_by_one(policy):
        return [simulate(args.scenario, policy, args.slots, seed=s, predictor="fa") for s in seeds]

    sc = load_scenario(args.scenario)
    alone, together = one_by_one(drl), simulate_many(sc, drl, args.slots, seeds, predictor="fa")
    same = all(np.array_equal(a.arrays[k], b.arrays[k]) for a, b in zip(alone, together, strict=True) for k in a.arrays)
    t_alone = _best(lambda: one_by_one(drl))
    t_together = _best(lambda: simulate_many(sc, drl, args.slots, seeds, predictor="fa"))
    t_greedy = _best(lambda: one_by_one(greedy))
    print(f"| {args.scenario}, {len(seeds)} replications x {args.slots} slots | ms per slot |\n| --- | ---: |")
    print(f"| FA-DRL (per-device network), one replication at a time | {1e3 * t_alone / n:.3f} |")
    print(f"| FA-DRL, the replications side by side | {1e3 * t_together / n:.3f} |")
    print(f"| greedy@fa | {1e3 * t_greedy / n:.3f} |")
    print(f"\nside by side {t_alone / t_together:.2f}x faster; FA-DRL side by side / greedy@fa = "
          f"{t_together / t_greedy:.2f}x (one at a time {t_alone / t_greedy:.2f}x); records identical: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
