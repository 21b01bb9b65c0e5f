"""Algorithm 3: choosing the reward weights (zeta_1, zeta_2), by an outer DQN and by plain grid search.

For each pair on the grid an inner DQN (Algorithm 1 or 2) is trained once with
those weights in eq. (reward_function) and cached in ``out/inner/``. Pulling
an arm evaluates its agent on fresh seeds and scores it with eq.
(reward_function_2), r_DQN = -A-bar(T) * R(T) * P-bar(T) (mean AoI, accumulative
regret, mean power in the reward's power unit).

* **grid search**: every pair once, on the same evaluation seeds; the best wins.
* **outer DQN**: state = D (the paper's "the states are the number of
  devices"), one action per pair, reward r_DQN; epsilon-greedy episodes, a
  replay memory and a target network as in the inner DQN. With one network
  size the state is constant, so this is a contextual bandit over the grid;
  its choice is argmax_a Q(D, a) after ``episodes`` pulls.

Note the formula's degeneracy, kept as the paper writes it: an agent with zero
accumulative regret scores r_DQN = 0, the best possible, whatever its AoI.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from desim_uav.atomic import atomic_write_text
from desim_uav.errors import DesimError
from desim_uav.metrics import summarize
from desim_uav.model.reward import power_in_reward_unit
from desim_uav.scenario import load_scenario
from desim_uav.simulation import simulate
from desim_uav.world import build_world
from policies.dqn.agent import DqnPolicy
from policies.dqn.config import DqnConfig
from policies.dqn.train import train


def parse_grid(text: str) -> list[tuple[float, float]]:
    """``"0,25,100x0,500,1000"`` -> the 9 pairs (zeta_1, zeta_2) of the product."""
    try:
        left, right = text.split("x")
        z1 = [float(v) for v in left.split(",") if v.strip()]
        z2 = [float(v) for v in right.split(",") if v.strip()]
    except ValueError:
        raise DesimError(f"--grid: expected 'z1,z1,...xz2,z2,...' such as 0,25,100x0,500,1000, got {text!r}") from None
    if not z1 or not z2 or any(v < 0 or not np.isfinite(v) for v in z1 + z2):
        raise DesimError(f"--grid: weights must be finite and >= 0, got {text!r}")
    return list(itertools.product(z1, z2))


def r_dqn(summary: dict, record_meta: dict) -> float:
    """eq. (reward_function_2): -A-bar(T) R(T) P-bar(T), power in the reward's unit."""
    _, _, unit = record_meta["reward"]
    power = power_in_reward_unit(summary["ergodic_power_w"], unit, record_meta["power_ref_w"])
    return -summary["ergodic_age"] * summary["accumulative_regret"] * power + 0.0  # no negative zero


@dataclass
class TuneResult:
    grid: list[tuple[float, float]]
    grid_scores: list[float]
    grid_choice: tuple[float, float]
    outer_q: list[float]
    outer_choice: tuple[float, float]
    pulls: list[dict[str, Any]] = field(default_factory=list)
    metrics: list[dict[str, float]] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "grid": [list(g) for g in self.grid],
            "grid_scores": self.grid_scores,
            "grid_choice": list(self.grid_choice),
            "outer_q": self.outer_q,
            "outer_choice": list(self.outer_choice),
            # agreement up to ties: the outer choice scores as well as the grid's best
            "agree": self.grid_scores[self.grid.index(self.outer_choice)] == max(self.grid_scores),
            "pulls": self.pulls,
            "metrics": self.metrics,
        }


def tune(
    scenario: Any,
    predictor: str,
    grid: list[tuple[float, float]],
    out: str | Path,
    inner_steps: int = 4000,
    episodes: int = 30,
    eval_slots: int = 500,
    seed: int = 0,
    progress=None,
    recipe: str = "tuned",
) -> TuneResult:
    """Run the grid search and the outer DQN of Algorithm 3 (see the module docstring).

    ``recipe`` names the inner DQNs' settings (:data:`policies.dqn.config.RECIPES`)."""
    sc = load_scenario(scenario)
    out = Path(out)
    agents: dict[int, DqnPolicy] = {}

    def agent(i: int) -> DqnPolicy:
        if i not in agents:
            z1, z2 = grid[i]
            sc_i = sc.override({"reward.zeta1": z1, "reward.zeta2": z2})
            run = out / "inner" / f"z1={z1:g}_z2={z2:g}"
            cfg = DqnConfig.from_recipe(recipe, total_timesteps=inner_steps, seed=seed, horizon=min(200, eval_slots))
            train(sc_i, predictor, cfg, run)
            agents[i] = DqnPolicy.load(run)
        return agents[i]

    def evaluate(i: int, eval_seed: int) -> tuple[float, dict]:
        z1, z2 = grid[i]
        sc_i = sc.override({"reward.zeta1": z1, "reward.zeta2": z2})
        rec = simulate(build_world(sc_i, eval_seed), agent(i), slots=eval_slots, predictor=predictor)
        s = summarize(rec)
        return r_dqn(s, rec.meta), s

    # -- plain grid search: every pair on the same seed ---------------------------------
    grid_scores, metrics = [], []
    for i in range(len(grid)):
        score, s = evaluate(i, 10_000 + seed)
        grid_scores.append(score)
        metrics.append({"zeta1": grid[i][0], "zeta2": grid[i][1], "r_dqn": score,
                        "ergodic_age": s["ergodic_age"], "accumulative_regret": s["accumulative_regret"],
                        "ergodic_power_w": s["ergodic_power_w"]})
        if progress:
            progress(i + 1, len(grid) + episodes)
    grid_choice = grid[int(np.argmax(grid_scores))]

    # -- Algorithm 3: the outer DQN over the same grid ------------------------------------
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    n = len(grid)
    q = nn.Sequential(nn.Linear(1, 32), nn.ReLU(), nn.Linear(32, n))
    target = nn.Sequential(nn.Linear(1, 32), nn.ReLU(), nn.Linear(32, n))
    target.load_state_dict(q.state_dict())
    opt = torch.optim.Adam(q.parameters(), lr=1e-2)
    state = torch.tensor([[sc.devices.count / 100.0]])  # the number of devices, scaled
    memory: list[tuple[int, float]] = []
    scale = max(1.0, max(abs(s) for s in grid_scores))  # rewards to O(1) for the network
    epsilon, pulls = 1.0, []
    for e in range(episodes):
        a = int(rng.integers(n)) if rng.random() < epsilon else int(q(state).argmax())
        score, _ = evaluate(a, 20_000 + seed + e)  # fresh evaluation seeds for every pull
        memory.append((a, score / scale))
        pulls.append({"episode": e, "zeta1": grid[a][0], "zeta2": grid[a][1], "r_dqn": score, "epsilon": epsilon})
        for _ in range(20):  # a few updates on a mini-batch of past pulls (terminal, so y = r)
            idx = rng.integers(0, len(memory), size=min(16, len(memory)))
            acts = torch.tensor([memory[i][0] for i in idx])
            ys = torch.tensor([memory[i][1] for i in idx], dtype=torch.float32)
            pred = q(state.expand(len(idx), 1)).gather(1, acts[:, None]).squeeze(1)
            loss = nn.functional.mse_loss(pred, ys)
            opt.zero_grad()
            loss.backward()
            opt.step()
        if e % 5 == 4:
            target.load_state_dict(q.state_dict())
        epsilon = max(0.05, epsilon * 0.9)
        if progress:
            progress(n + e + 1, n + episodes)
    with torch.no_grad():
        outer_q = (q(state)[0] * scale).tolist()
    outer_choice = grid[int(np.argmax(outer_q))]
    res = TuneResult(grid, grid_scores, grid_choice, outer_q, outer_choice, pulls, metrics)
    atomic_write_text(out / "tune.json", json.dumps(res.as_dict(), indent=2) + "\n")
    return res
