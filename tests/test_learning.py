"""The default DQN recipe learns: seeded end-to-end checks that run in the default suite.

1. On a small AoI-only genie case (paper preset cut to a 7 x 7 grid, one UAV, five devices, zeta1 =
   zeta2 = 0) the default recipe, ``tuned``, trained for 20 000 steps must beat random walk clearly and
   come within 5 % of greedy-genie, measured here on the same evaluation seeds (1.03-1.04x greedy-genie
   over training seeds 0-5). At 40 000 steps the same case is 1.01-1.04x greedy-genie over three training
   seeds (docs/PERFORMANCE.md, the ladder's "small" rows); ``table1`` (the paper's literal settings) is
   worse than random walk at this budget, so the bounds below fail for it.
2. The same small case with the paper's zeta = (25, 500) and the FA: the agent must earn more reward
   than greedy fed the same FA on every paired evaluation seed. Greedy's score A p-hat is one of the
   network's inputs, so at zeta = 0 matching greedy could be read off it; only here, where the power and
   the regret of a silent device weigh, does beating greedy show that something beyond it was learned.
"""

from __future__ import annotations

import pytest

pytest.importorskip("torch")
pytest.importorskip("gymnasium")

import numpy as np  # noqa: E402

from analysis import simulate  # noqa: E402
from desim_uav.lockstep import simulate_many  # noqa: E402
from desim_uav.metrics import summarize  # noqa: E402
from desim_uav.scenario import preset  # noqa: E402
from policies import make_policy  # noqa: E402
from policies.dqn.config import DqnConfig  # noqa: E402
from policies.dqn.train import train  # noqa: E402
from policies.registry import resolve_policy  # noqa: E402

SMALL = {"grid.cells": 7, "uav.count": 1, "devices.count": 5, "reward.zeta1": 0.0, "reward.zeta2": 0.0}
SEEDS = (1000, 1001, 1002)
SLOTS = 1500


def _mean_aoi(sc, policy: str) -> float:
    ages = [summarize(simulate(sc, make_policy(policy), SLOTS, seed=s, predictor="genie"))["ergodic_age"] for s in SEEDS]
    return sum(ages) / len(ages)


def test_default_recipe_beats_random_walk_and_nears_greedy_genie(tmp_path):
    sc = preset("paper").override(SMALL)
    cfg = DqnConfig.from_recipe("tuned", total_timesteps=20_000, seed=0)
    train(sc, "genie", cfg, tmp_path / "run")
    drl, rw, greedy = _mean_aoi(sc, str(tmp_path / "run")), _mean_aoi(sc, "random"), _mean_aoi(sc, "greedy")
    assert greedy < rw  # the case has room to learn: greedy-genie is far ahead of random walk (0.75x)
    # over training seeds 0-5 at this budget: drl / rw 0.766-0.779 (mean 0.772, sd 0.004), drl / greedy
    # 1.027-1.043 (mean 1.034, sd 0.006); the training is seeded, so this seed's ratio is fixed on a platform
    assert drl < 0.79 * rw, (drl, rw, greedy)
    assert drl < 1.05 * greedy, (drl, rw, greedy)


def test_default_recipe_earns_more_than_greedy_fed_the_same_fa_in_paired_seeds(tmp_path):
    sc = preset("paper").override({k: v for k, v in SMALL.items() if not k.startswith("reward.")})
    assert (sc.reward.zeta1, sc.reward.zeta2) == (25.0, 500.0)  # the paper's weights
    train(sc, "fa", DqnConfig.from_recipe("tuned", total_timesteps=10_000, seed=0), tmp_path / "run")
    seeds = tuple(range(1000, 1006))

    def rewards(policy: str) -> np.ndarray:
        pol, _ = resolve_policy(policy)
        return np.array([summarize(r)["mean_reward"] for r in simulate_many(sc, pol, SLOTS, seeds, predictor="fa")])

    drl, greedy, rw = rewards(str(tmp_path / "run")), rewards("greedy@fa"), rewards("random")
    diff = drl - greedy
    # measured over training seeds 0-2 at 10k steps: mean paired difference +6.2 to +7.0 per slot, the
    # smallest single seed's +4.6 (greedy@fa -27.4, random walk -54.2)
    assert diff.min() > 2.0, (drl, greedy)
    assert greedy.mean() > rw.mean()  # greedy is a real baseline here, far ahead of random walk
