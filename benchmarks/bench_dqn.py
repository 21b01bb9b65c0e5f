"""Training throughput: our DQN trainer vs Stable-Baselines3's DQN, same env, network and training frequency.

    python benchmarks/bench_dqn.py [--steps 6000] [--scenario paper]

Both train on ``desim_uav/UavAoI-v0`` with the FA predictor, an MLP
(64, 128, 128, 64), batch 64, one gradient step every ``--train-frequency``
environment steps after 1 000 learning-starts steps, one torch thread (our ``table1`` recipe; its gamma
is per slot, SB3's per step, which changes the targets, not the cost). Reports environment steps per
second of each and the ratio, and ours with the ``tuned`` recipe (what ``desim-uav train`` runs by
default) with and without its held-out evaluations and its decomposed Q. SB3 is a benchmark-only
dependency.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time

import torch


def ours(scenario: str, steps: int, freq: int | None, recipe: str = "table1", **settings) -> float:
    from policies.dqn.config import DqnConfig
    from policies.dqn.train import train

    d = tempfile.mkdtemp()
    try:
        t = time.perf_counter()
        extra = ({} if freq is None else {"train_frequency": freq}) | settings
        cfg = DqnConfig.from_recipe(recipe, total_timesteps=steps, learning_starts=1000, horizon=200, **extra)
        train(scenario, "fa", cfg, d)
        return steps / (time.perf_counter() - t)
    finally:
        shutil.rmtree(d)


def sb3(scenario: str, steps: int, freq: int) -> float:
    import stable_baselines3 as sb

    from desim_uav.envs import UavAoIEnv

    env = UavAoIEnv(scenario=scenario, predictor="fa", horizon=200)
    model = sb.DQN(
        "MlpPolicy", env, learning_rate=4e-4, gamma=0.99, buffer_size=100_000, batch_size=64,
        learning_starts=1000, train_freq=freq, gradient_steps=1, target_update_interval=500,
        policy_kwargs={"net_arch": [64, 128, 128, 64]}, seed=0, verbose=0, device="cpu",
    )
    t = time.perf_counter()
    model.learn(total_timesteps=steps)
    return steps / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=6000)
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--train-frequency", type=int, default=4)
    args = ap.parse_args()
    torch.set_num_threads(1)
    a = ours(args.scenario, args.steps, args.train_frequency)
    b = sb3(args.scenario, args.steps, args.train_frequency)
    print(f"| trainer | env steps/s |\n| --- | ---: |\n| desim-uav DQN | {a:,.0f} |\n| Stable-Baselines3 DQN | {b:,.0f} |")
    print(f"\nratio {a / b:.2f}x ({args.steps} steps, {args.scenario}, train_frequency {args.train_frequency})")
    print("\n| desim-uav DQN, `tuned` recipe (per-device network, train_frequency 8, batch 128) | env steps/s |")
    print("| --- | ---: |")
    for label, settings in (("as `desim-uav train` runs it (decomposed Q, held-out evaluations)", {}),
                            ("without the held-out evaluations (`eval_every=0`)", {"eval_every": 0}),
                            ("without the decomposition either (`decompose=false`)", {"eval_every": 0, "decompose": False})):
        c = ours(args.scenario, args.steps, None, "tuned", **settings)
        print(f"| {label} | {c:,.0f} |")


if __name__ == "__main__":
    main()
