"""Table III: the reward over training episodes (D = 10, U = 2, zeta = (25, 500)).

Read from the ``log.csv`` of Fig. 8's agents (trained here if missing): one
row per checkpoint episode e_i, evenly spaced from 1 to the last episode (the
paper: 1, 2000, ..., 10000). Each cell is the mean training-episode reward
sum_t r(t) (eq. (reward_function), exploration included) over the episodes
after the previous checkpoint up to e_i; the first row is episode 1 alone.
With several training seeds an episode's reward is the mean over the agents of
every seed.

Writes table3.csv, table3.md, table3.{png,pdf} (every episode's reward, with a
moving average) and table3_summary.json (each row's mean, spread and episode
count, from which :mod:`paper_figures.claims` judges the trend).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from paper_figures import agent_cache, fig8, runner, style, writers
from paper_figures.plotting import figure, finish
from paper_figures.profiles import Profile
from paper_figures.runner import Progress
from paper_figures.style import COLORS

PAPER = {1: -5700, 2000: -4145, 4000: -1950, 6000: -1660, 8000: -1090, 10000: -980}


def checkpoints(n_episodes: int, rows: int) -> list[int]:
    """Episode 1, then ``rows - 1`` evenly spaced up to ``n_episodes`` (as the paper's 1, 2000, ..., 10000), distinct."""
    k = max(2, rows) - 1
    return sorted({1, *(max(1, round(n_episodes * i / k)) for i in range(1, k + 1))})


def block_means(rewards: np.ndarray, marks: list[int]) -> list[float]:
    """Mean of rewards[prev:e] for each mark e (1-based, increasing): episode 1 alone, then each block."""
    return [b["mean"] for b in blocks(rewards, marks)]


def blocks(rewards: np.ndarray, marks: list[int]) -> list[dict[str, float]]:
    """Each row's episodes rewards[prev:e]: their mean, standard deviation (ddof 1; 0 for one) and count."""
    out, prev = [], 0
    for e in marks:
        r = np.asarray(rewards[prev:e], dtype=float)
        out.append({"mean": float(r.mean()), "sd": float(r.std(ddof=1)) if r.size > 1 else 0.0, "n": int(r.size)})
        prev = e
    return out


def run(profile: Profile, out_dir: Path, progress: Progress | None = None) -> list[Path]:
    """Table III: reward over training episodes, from the agents' training logs."""
    out_dir = Path(out_dir)
    runs = fig8.agents(profile, out_dir, progress)
    logs = {fig8.drl_label(p): [agent_cache.log_rows(r) for r in folders] for p, folders in runs.items()}
    n = min(len(rows) for seeds in logs.values() for rows in seeds)
    marks = checkpoints(n, profile.table3_rows)
    rewards = {k: np.mean([[row["episode_reward"] for row in rows[:n]] for rows in seeds], axis=0)
               for k, seeds in logs.items()}
    cols = {"episode": marks}
    for k, r in rewards.items():
        cols[k] = block_means(r, marks)
    header = list(cols)
    rows = [[marks[i], *[f"{cols[k][i]:.0f}" for k in rewards]] for i in range(len(marks))]
    written = [writers.write_csv(out_dir / "table3.csv", cols)]
    note = (f"Mean training-episode reward (sum over {profile.horizon} slots of r(t), with exploration) over the "
            f"episodes since the previous row; profile {profile.name}, {n} episodes per agent, mean over training seeds "
            f"{', '.join(map(str, profile.train_seeds))}. "
            "The paper (LSTM-DRL, 50 000 episodes of unstated length): "
            + ", ".join(f"episode {e}: {v}" for e, v in PAPER.items()) + ".")
    written.append(writers.write_markdown(out_dir / "table3.md", header, rows, note))

    fig, (ax,) = figure()
    ep = np.arange(1, n + 1)
    w = max(1, n // 10)
    for k, r in rewards.items():
        ax.plot(ep, r, color=COLORS.get(k), alpha=0.25, lw=0.8)
        smooth = np.convolve(r, np.ones(w) / w, mode="valid")
        ax.plot(ep[w - 1:], smooth, color=COLORS.get(k), label=f"{k} ({w}-episode mean)")
    ax.set_xlabel("training episode")
    ax.set_ylabel(f"episode reward $\\sum_t r(t)$ over {profile.horizon} slots")
    written += finish(fig, [ax], out_dir / "table3", "Table III: reward over training episodes", style.caption(profile))
    trend = {k: {"first": cols[k][0], "last": cols[k][-1], "rises": cols[k][-1] > cols[k][0]} for k in rewards}
    written.append(writers.write_json(out_dir / "table3_summary.json", {
        "profile": profile.name, "episodes": n, "checkpoints": marks, "rewards": {k: cols[k] for k in rewards},
        "blocks": {k: blocks(r, marks) for k, r in rewards.items()}, "trend": trend, "paper": PAPER,
    }))
    return written


if __name__ == "__main__":
    raise SystemExit(runner.script_main("table3", run))
