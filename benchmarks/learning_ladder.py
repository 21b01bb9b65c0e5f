"""Does the default DQN recipe learn? Paired comparisons on cases with known answers, as a Markdown table.

    python benchmarks/learning_ladder.py [--cases small,zeta0,paper-genie,paper-fa] [--seeds 0,1,2]
                                         [--set network.decompose=false] [--budget 0.5] [--jobs 2] [--out runs/ladder]

Each case trains one agent per training seed with ``tuned`` (``desim-uav train``'s default;
``--set`` overrides settings as in ``train --set``) and evaluates it, random walk (RW) and greedy
fed by the same predictor on 10 evaluation seeds (common random numbers). It reports the
agent's ergodic AoI and mean reward r(t), each as a ratio to greedy's and RW's, and the paired
reward difference agent - greedy with its 95 % t-interval over the evaluation seeds (positive:
the agent earns more than greedy on its own objective).

Cases (D devices, U UAVs, grid, zeta, predictor, steps):

* ``small``: D = 5, U = 1, 7 x 7, zeta = 0, genie, 40 000 steps
* ``zeta0``: ``paper`` (D = 10, U = 2), zeta = 0, genie, 100 000 steps
* ``paper-genie``: ``paper``, zeta = (25, 500), genie, 60 000 steps (the quick profile's budget)
* ``paper-fa``: ``paper``, zeta = (25, 500), FA, 60 000 steps
* ``zeta0-fa``: ``paper``, zeta = 0, FA, 100 000 steps: the reward is the AoI alone, so greedy fed the same FA
  is the rung (the agent must age no more than it)
* ``paper-lstm``, ``paper-lstm-prob`` (not run by default): LSTM-DRL as ``paper-fa``, its state the predicted
  activity vector (the paper's) or the LSTM's probabilities (``observation.lstm_output``)

``--budget`` multiplies every case's steps (a recipe that learns faster is judged at its own budget).
Training runs are folders under ``--out`` (reused when rerun: training resumes or returns at once).
steps/s is the training's own rate from its log.csv, with ``--jobs`` trainings sharing the cores.
"""

from __future__ import annotations

import argparse
import csv
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from analysis.confidence import t_interval
from desim_uav.lockstep import simulate_many
from desim_uav.metrics import summarize
from desim_uav.scenario import preset
from policies.dqn.config import parse_settings
from policies.registry import resolve_policy

CASES = {
    "small": ({"grid.cells": 7, "uav.count": 1, "devices.count": 5, "reward.zeta1": 0.0, "reward.zeta2": 0.0},
              "genie", 40_000),
    "zeta0": ({"reward.zeta1": 0.0, "reward.zeta2": 0.0}, "genie", 100_000),
    "paper-genie": ({}, "genie", 60_000),
    "paper-fa": ({}, "fa", 60_000),
    "zeta0-fa": ({"reward.zeta1": 0.0, "reward.zeta2": 0.0}, "fa", 100_000),
    "paper-lstm": ({}, "lstm", 60_000),
    "paper-lstm-prob": ({"observation.lstm_output": "probability"}, "lstm", 60_000),
}
DEFAULT_CASES = ("small", "zeta0", "zeta0-fa", "paper-genie", "paper-fa")
EVAL_SEEDS = tuple(range(1000, 1010))
EVAL_SLOTS = 4000


def _train(job: tuple) -> tuple[str, int, Path, float]:
    from policies.dqn.config import DqnConfig
    from policies.dqn.train import train

    case, seed, settings, budget, out = job
    over, predictor, steps = CASES[case]
    cfg = DqnConfig.from_settings("tuned", {"total_timesteps": round(steps * budget), "seed": seed, **settings})
    run = Path(out) / f"{case}_s{seed}"
    train(preset("paper").override(over), predictor, cfg, run)
    with open(run / "log.csv") as fh:  # the training's own rate (its last row), also for a run trained before
        rate = float(list(csv.DictReader(fh))[-1]["steps_per_s"])
    return case, seed, run, rate


def _scores(sc, policy: str, predictor: str) -> dict[str, np.ndarray]:
    pol, _ = resolve_policy(policy)
    rows = [summarize(r) for r in simulate_many(sc, pol, EVAL_SLOTS, EVAL_SEEDS, predictor=predictor)]
    return {k: np.array([r[k] for r in rows], dtype=float)
            for k in ("ergodic_age", "mean_reward", "accumulative_regret", "ergodic_power_w")}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES), help=f"any of {', '.join(CASES)}")
    ap.add_argument("--seeds", default="0,1,2", help="training seeds")
    ap.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help="a DQN setting over tuned, by its path (update.batch_size=64)")
    ap.add_argument("--budget", type=float, default=1.0, help="multiplies every case's training steps (default 1)")
    ap.add_argument("--jobs", type=int, default=2, help="trainings at once")
    ap.add_argument("--out", default="runs/ladder")
    ap.add_argument("--plots", default=None, metavar="DIR",
                    help="also draw each case's learning curves (training-episode AoI and reward against steps, "
                    "beside RW and greedy) to DIR/<case>.png")
    args = ap.parse_args(argv)
    cases = [c for c in args.cases.split(",") if c]
    unknown = [c for c in cases if c not in CASES]
    if unknown:
        ap.error(f"--cases: unknown {unknown}; known: {', '.join(CASES)}")
    settings = parse_settings(args.set)  # as `desim-uav train --set` reads them
    seeds = [int(s) for s in args.seeds.split(",")]
    if not 0 < args.budget <= 100:
        ap.error(f"--budget: expected a factor in (0, 100], got {args.budget}")
    jobs = [(c, s, settings, args.budget, args.out) for c in cases for s in seeds]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        trained = list(pool.map(_train, jobs))
    print("| case | seed | steps/s | AoI | AoI / greedy | AoI / RW | regret / RW | power / RW | reward "
          "| greedy's reward | agent − greedy reward [95 % CI] |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |")
    base: dict[str, tuple] = {}
    for case, seed, run, rate in trained:
        over, predictor, _ = CASES[case]
        sc = preset("paper").override(over)
        if case not in base:
            base[case] = (_scores(sc, "random", predictor), _scores(sc, f"greedy@{predictor}", predictor))
        rw, g = base[case]
        m = _scores(sc, str(run), predictor)
        ci = t_interval(m["mean_reward"] - g["mean_reward"])
        a = m["ergodic_age"].mean()
        print(f"| {case} | {seed} | {rate:.0f} | {a:.2f} | {a / g['ergodic_age'].mean():.3f} | "
              f"{a / rw['ergodic_age'].mean():.3f} | "
              f"{m['accumulative_regret'].mean() / max(rw['accumulative_regret'].mean(), 1e-9):.3f} | "
              f"{m['ergodic_power_w'].mean() / rw['ergodic_power_w'].mean():.3f} | {m['mean_reward'].mean():.2f} | "
              f"{g['mean_reward'].mean():.2f} | {ci.mean:+.2f} [{ci.low:+.2f}, {ci.high:+.2f}] |")
    if args.plots:
        for case in dict.fromkeys(c for c, *_ in trained):
            runs = [(seed, run) for c, seed, run, _ in trained if c == case]
            _plot(case, runs, *base[case], Path(args.plots) / f"{case}.png")
    return 0


def _plot(case: str, runs, rw: dict, greedy: dict, path: Path) -> None:
    """Training-episode mean AoI and mean reward per slot (exploration included, 10-episode running mean)
    against steps, one line per training seed, with RW's and greedy's evaluation means as references."""
    from analysis.plots import plt, save_figure

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for seed, run in runs:
        with open(run / "log.csv") as fh:
            rows = list(csv.DictReader(fh))
        step = np.array([float(r["step"]) for r in rows])
        slots = np.diff(np.concatenate([[0.0], step])) / max(1, CASES[case][0].get("uav.count", 2))
        for ax, key in zip(axes, ("mean_aoi", "episode_reward"), strict=True):
            y = np.array([float(r[key]) for r in rows])
            if key == "episode_reward":
                y = y / slots  # per slot, comparable with the evaluations' mean r(t)
            k = min(10, len(y))
            ax.plot(step[k - 1:], np.convolve(y, np.ones(k) / k, mode="valid"), lw=1.2, label=f"DQN, seed {seed}")
    for ax, key, label in zip(axes, ("ergodic_age", "mean_reward"), ("ergodic AoI", "mean reward r(t)"), strict=True):
        ax.axhline(rw[key].mean(), color="tab:gray", ls="--", label="RW")
        ax.axhline(greedy[key].mean(), color="tab:pink", ls="--", label="greedy")
        ax.set_xlabel("training step (one UAV decision)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{case}: training episodes (with exploration) against RW and greedy on 10 evaluation seeds",
                 fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path.with_suffix(""))


if __name__ == "__main__":
    raise SystemExit(main())
