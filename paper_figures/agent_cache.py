"""The figures' trained DQN agents, cached in the output folder and shared by every figure.

Layout of an output folder::

    OUT/fig8a.png, fig8a.pdf, fig8a.csv, fig8_summary.json, table2.csv, table2.md, ...
    OUT/agents/<predictor>_z<z1>-<z2>_n<steps>_s<seed>_<scenario digest>_<DQN settings digest>/   DQN run folders
    OUT/evals/<key>.json + <key>.npz                                         cached evaluations (eval_cache.py)

An agent folder is keyed by everything that determines it (predictor, the
scenario's TOML, which holds zeta, the number of steps and the seed), so every
figure that needs that agent finds it: Fig. 8, Fig. 4b, Tables II and III and
Fig. 9 share them. :func:`policies.dqn.train.train` returns at once for a
finished run and resumes an interrupted one from its last checkpoint; a file
lock lets a second process on the same OUT wait for an agent, then reuse it.
"""

from __future__ import annotations

import csv
import hashlib
import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from desim_uav.scenario import dump_toml, load_scenario
from paper_figures.profiles import Profile
from paper_figures.runner import Progress, report


def scenario_for(profile: Profile, zeta: tuple[float, float] | None = None):
    """The profile's scenario with reward weights ``zeta`` (default: the profile's)."""
    z1, z2 = profile.zeta if zeta is None else zeta
    return load_scenario(profile.scenario).override({
        "reward.zeta1": float(z1), "reward.zeta2": float(z2),
        "observation.lstm_train_slots": profile.lstm_train_slots,  # what LSTM-DRL's online predictor trains on
    })


def digest(scenario) -> str:
    return hashlib.sha256(dump_toml(load_scenario(scenario), with_docs=False).encode()).hexdigest()[:10]


def dqn_config(profile: Profile, n_uavs: int):
    from policies.dqn.config import DqnConfig

    settings = dict(total_timesteps=profile.train_steps(n_uavs), horizon=profile.horizon, seed=profile.seed,
                    learning_starts=profile.learning_starts)
    if DqnConfig.from_recipe(profile.recipe, **settings).eval_every:  # the recipe selects held-out best weights
        settings["eval_slots"] = profile.selection_slots
    return DqnConfig.from_recipe(profile.recipe, **settings)


def agent(profile: Profile, scenario, predictor: str, out_dir: Path, progress: Progress | None = None,
          label: str = "") -> Path:
    """The run folder of a DQN trained on ``scenario`` with ``predictor``; trained only if not there yet."""
    from policies.dqn.train import train

    sc = load_scenario(scenario)
    cfg = dqn_config(profile, sc.uav.count)
    z1, z2 = sc.reward.zeta1, sc.reward.zeta2
    run = (Path(out_dir) / "agents"
           / f"{predictor}_z{z1:g}-{z2:g}_n{cfg.total_timesteps}_s{cfg.seed}_{digest(sc)}_{cfg.digest()[:8]}")
    what = f"{label}train {predictor}-DRL z=({z1:g}, {z2:g})"
    with _locked(run.with_name(run.name + ".lock")):  # a second process on the same OUT waits, then reuses it
        train(sc, predictor, cfg, run, progress=(lambda s, n: report(progress, what, s, n)) if progress else None)
    return run


@contextmanager
def _locked(path: Path) -> Iterator[None]:
    """An exclusive advisory lock (``fcntl.flock``) on ``path`` while the block runs."""
    import fcntl

    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def log_rows(run_dir: Path) -> list[dict[str, float]]:
    """The per-episode rows of a run's ``log.csv`` (step, episode, episode_reward, mean_aoi, ...)."""
    with (Path(run_dir) / "log.csv").open() as fh:
        return [{k: float(v) if v not in ("", "nan") else math.nan for k, v in row.items()} for row in csv.DictReader(fh)]
