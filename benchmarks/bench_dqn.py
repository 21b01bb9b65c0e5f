"""Training throughput: our DQN trainer vs Stable-Baselines3's DQN, same env, network and training frequency.

    python benchmarks/bench_dqn.py [--steps 6000] [--scenario paper] [--profile]

Two pairs, each timed in the same run, one torch thread, 1 000 learning-starts steps, both on
``desim_uav/UavAoI-v0`` with the FA predictor:

* Table I's MLP (64, 128, 128, 64), batch 64, one gradient step every ``--train-frequency``
  environment steps (our ``table1`` recipe);
* the default recipe's per-device network (``policies/dqn/device_network.py``, its width and post-move
  distances), with its batch, gradient-step frequency, reward scale and gamma: ours is ``tuned`` without the
  decomposed Q (SB3 has no counterpart) and without the held-out evaluations, SB3's DQN gets the same
  module as its Q-network through a policy class.

``--profile`` instead runs ``tuned`` once (without held-out evaluations) under cProfile and prints where
its time goes: gradient steps, environment steps, the acting forward pass, the rest; then, outside the
profiler, one gradient step's time on real batches, the matrix products' share of it (torch's profiler), and
the env steps/s that the gradient steps alone allow (train_frequency / the step's time: the trainer's speed
if the environment, acting and the rest cost nothing), beside the environment alone in the same run.

Our gamma is per slot, SB3's per step, and ours masks invalid actions in acting and in the targets
while SB3 does not: that changes the targets, not the cost. Also reports ``tuned`` as ``desim-uav
train`` runs it (decomposed, with its held-out evaluations), against SB3 both without evaluations and with
the same ones through its ``EvalCallback``. SB3 is a benchmark-only dependency.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time

import torch


def ours(scenario: str, steps: int, freq: int | None, recipe: str = "table1", settings: dict | None = None) -> float:
    from policies.dqn.config import DqnConfig
    from policies.dqn.train import train

    d = tempfile.mkdtemp()
    try:
        t = time.perf_counter()
        extra = ({} if freq is None else {"update.train_frequency": freq}) | (settings or {})
        cfg = DqnConfig.from_settings(recipe, {"total_timesteps": steps, "update.learning_starts": 1000, "horizon": 200,
                                               **extra})
        train(scenario, "fa", cfg, d)
        return steps / (time.perf_counter() - t)
    finally:
        shutil.rmtree(d)


def _device_policy(env, tuned):
    """An SB3 DQN policy class whose Q-network is our per-device network for ``env``'s world, shaped as
    the recipe ``tuned`` (a DqnConfig) shapes it."""
    from stable_baselines3.dqn.policies import DQNPolicy

    from desim_uav.envs.features import cell_fraction
    from policies.dqn.device_network import DeviceQNetwork

    core = env.unwrapped.core
    grid = core.scenario.grid.cells
    cells = cell_fraction(core.device_cell, grid)

    class DevicePolicy(DQNPolicy):
        def make_q_net(self):
            net = super().make_q_net()
            net.q_net = DeviceQNetwork(core.n_devices, core.n_uavs, tuned.network.width, cells,
                                       tuned.network.move_features, grid).to(self.device)
            return net

    return DevicePolicy


def sb3(scenario: str, steps: int, freq: int, tuned=None, evaluate: bool = False) -> float:
    """SB3's DQN with Table I's MLP, or with ``tuned`` (a DqnConfig) the default recipe's network.

    ``evaluate``: also the held-out evaluations the default recipe runs (``eval.every``,
    ``eval.episodes`` of ``eval.slots`` slots, policies/dqn/selection.py), through SB3's own
    ``EvalCallback`` and one more ``evaluate_policy`` at the end, as ours does.
    """
    import stable_baselines3 as sb
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    from desim_uav.envs import UavAoIEnv

    env = UavAoIEnv(scenario=scenario, predictor="fa", horizon=200)
    if tuned is None:
        policy, kwargs = "MlpPolicy", {"batch_size": 64, "gamma": 0.99, "learning_rate": 4e-4,
                                       "policy_kwargs": {"net_arch": [64, 128, 128, 64]}}
    else:  # the default recipe's network, batch, gamma, learning rate and reward scale
        u = tuned.update
        env = _scaled_reward(env, u.reward_scale)
        policy, kwargs = _device_policy(env, tuned), {"batch_size": u.batch_size, "gamma": u.gamma,
                                                     "learning_rate": u.learning_rate}
    model = sb.DQN(
        policy, env, buffer_size=100_000, learning_starts=1000, train_freq=freq,
        gradient_steps=1, target_update_interval=500, seed=0, verbose=0, device="cpu", **kwargs,
    )
    callback = None
    if evaluate:
        ev = tuned.eval
        held_out = Monitor(UavAoIEnv(scenario=scenario, predictor="fa", horizon=ev.slots))
        callback = EvalCallback(held_out, n_eval_episodes=ev.episodes, eval_freq=ev.every, verbose=0)
    t = time.perf_counter()
    model.learn(total_timesteps=steps, callback=callback)
    if evaluate:
        evaluate_policy(model, held_out, n_eval_episodes=tuned.eval.episodes)
    return steps / (time.perf_counter() - t)


def env_ceiling(scenario: str, steps: int) -> float:
    """Env steps/s with random valid actions through the Gym env fed by the FA (no learner): the ceiling."""
    import numpy as np

    from desim_uav.envs import UavAoIEnv

    env, rng = UavAoIEnv(scenario=scenario, predictor="fa", horizon=200), np.random.default_rng(0)
    t = time.perf_counter()
    _, info = env.reset(seed=0)
    for _ in range(steps):
        valid = np.flatnonzero(info["action_mask"])
        _, _, _, truncated, info = env.step(int(valid[rng.integers(len(valid))]))
        if truncated:
            _, info = env.reset()
    return steps / (time.perf_counter() - t)


def _scaled_reward(env, scale: float):
    import gymnasium as gym

    return gym.wrappers.TransformReward(env, lambda r: r * scale)


def profile(scenario: str, steps: int) -> None:
    """Shares of a ``tuned`` run's time (cProfile's cumulative times of the named functions)."""
    import cProfile
    import pstats

    pr = cProfile.Profile()
    pr.enable()
    rate = ours(scenario, steps, None, "tuned", {"eval": None})
    pr.disable()
    stats = pstats.Stats(pr).stats  # (file, line, name) -> (calls, primitive calls, own, cumulative, callers)
    total = sum(v[2] for v in stats.values())

    def cum(file_end: str, name: str) -> float:
        return sum(v[3] for (f, _, n), v in stats.items() if f.endswith(file_end) and n == name)

    parts = {
        "gradient steps (policies/dqn/train.py::Run.learn)": cum("dqn/train.py", "learn"),
        "environment steps (UavAoIEnv.step)": cum("envs/gym_env.py", "step"),
        "acting: the numpy forward pass (device_network.py)": cum("dqn/device_network.py", "forward"),
    }
    print(f"`tuned`, {steps} steps on {scenario}, no held-out evaluations: {rate:,.0f} env steps/s under cProfile\n")
    print("| where | share |\n| --- | ---: |")
    for what, t in parts.items():
        print(f"| {what} | {t / total:.0%} |")
    print(f"| the rest (replay, ε-greedy, states, masks, bookkeeping) | {1 - sum(parts.values()) / total:.0%} |")
    step, mm, freq = gradient_step(scenario)
    cap, ceiling = freq / step, env_ceiling(scenario, steps)
    print(f"\none gradient step {step * 1e3:.2f} ms, matrix products {mm:.0%} of it, one every {freq} env steps: the "
          f"gradient steps alone allow {cap:,.0f} env steps/s; the environment alone {ceiling:,.0f} "
          f"({cap / ceiling:.1%} of it)")


def gradient_step(scenario: str, repeats: int = 100) -> tuple[float, float, int]:
    """(seconds per gradient step of ``tuned`` on batches from 3 000 random-action transitions, the share of
    its self time in matrix products, train_frequency)."""
    import tempfile
    from pathlib import Path

    from torch.profiler import ProfilerActivity
    from torch.profiler import profile as torch_profile

    from desim_uav.scenario import load_scenario
    from policies.dqn.config import DqnConfig
    from policies.dqn.train import Run

    cfg = DqnConfig.from_recipe("tuned", total_timesteps=10_000, eval=None)
    u = cfg.update
    with tempfile.TemporaryDirectory() as d:
        run = Run(load_scenario(scenario), "fa", cfg, Path(d), None)
        run.start()
        obs, info = run.obs, run.info
        for _ in range(3000):
            obs, done, info = run.store(obs, info, run.uniform(info["action_mask"]), -1)
            if done:
                obs, info = run.env.reset()

        def one() -> None:
            batch = run.memory.sample(u.batch_size, run.rng)
            run.optimizer.zero_grad()
            with torch.enable_grad():
                run.loss_fn(run.q, run.target, batch, None).backward()
            run.optimizer.step()

        for _ in range(10):
            one()
        t = time.perf_counter()
        for _ in range(repeats):
            one()
        step = (time.perf_counter() - t) / repeats
        with torch_profile(activities=[ProfilerActivity.CPU]) as prof:
            for _ in range(20):
                one()
    ev = prof.key_averages()
    mm = sum(e.self_cpu_time_total for e in ev if e.key in ("aten::mm", "aten::addmm", "aten::bmm"))
    return step, mm / sum(e.self_cpu_time_total for e in ev), u.train_frequency


def main() -> None:
    from policies.dqn.config import DqnConfig

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=6000)
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--train-frequency", type=int, default=4)
    ap.add_argument("--profile", action="store_true", help="only profile `tuned` and print where its time goes")
    args = ap.parse_args()
    torch.set_num_threads(1)
    if args.profile:
        profile(args.scenario, args.steps)
        return
    a = ours(args.scenario, args.steps, args.train_frequency)
    b = sb3(args.scenario, args.steps, args.train_frequency)
    print(f"| trainer | env steps/s |\n| --- | ---: |\n| desim-uav DQN | {a:,.0f} |\n| Stable-Baselines3 DQN | {b:,.0f} |")
    print(f"\nratio {a / b:.2f}x ({args.steps} steps, {args.scenario}, train_frequency {args.train_frequency})")
    c = ours(args.scenario, args.steps, None, "tuned", {"eval": None, "network.decompose": False})
    tuned = DqnConfig.from_recipe("tuned")
    d = sb3(args.scenario, args.steps, tuned.update.train_frequency, tuned)
    e = ours(args.scenario, args.steps, None, "tuned")
    f = sb3(args.scenario, args.steps, tuned.update.train_frequency, tuned, evaluate=True)
    g = env_ceiling(args.scenario, args.steps)
    print("\n| the default recipe's per-device network | env steps/s |\n| --- | ---: |")
    print(f"| desim-uav DQN, `tuned` without decomposition and evaluations | {c:,.0f} |")
    print(f"| Stable-Baselines3 DQN, same module | {d:,.0f} |")
    print(f"| desim-uav DQN, `tuned` as `desim-uav train` runs it | {e:,.0f} |")
    print(f"| Stable-Baselines3 DQN, same module, with the same held-out evaluations (EvalCallback) | {f:,.0f} |")
    print(f"| the environment alone: random valid actions through the Gym env, FA | {g:,.0f} |")
    print(f"\nratio, same network {c / d:.2f}x; the default recipe against SB3 on the same network {e / d:.2f}x, "
          f"against SB3 with the same evaluations {e / f:.2f}x; the default recipe at {e / g:.1%} of the env's own "
          "speed")


if __name__ == "__main__":
    main()
