"""The default DQN recipe learns: a seeded end-to-end check that runs in the default suite.

On a small AoI-only genie case (paper preset cut to a 7 x 7 grid, one UAV, five devices, zeta1 =
zeta2 = 0) the default recipe, ``tuned``, trained for 20 000 steps must beat random walk clearly and
come near greedy-genie, measured here on the same evaluation seeds (1.03-1.04x greedy-genie over
training seeds 0-5, the bounds below being those ratios' mean + 4 sd). At 40 000 steps the same case
is 1.01-1.04x greedy-genie over three training seeds (docs/PERFORMANCE.md, the ladder's "small"
rows); ``table1`` (the paper's literal settings) is worse than random walk at this budget, so the
bounds below fail for it.
"""

from __future__ import annotations

import pytest

pytest.importorskip("torch")
pytest.importorskip("gymnasium")

from desim_uav.metrics import summarize  # noqa: E402
from desim_uav.scenario import preset  # noqa: E402
from desim_uav.simulation import simulate  # noqa: E402
from policies import make_policy  # noqa: E402
from policies.dqn.config import DqnConfig  # noqa: E402
from policies.dqn.train import train  # noqa: E402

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
    # bounds: mean + 4 sd of the ratios over training seeds 0-5 at this budget, rounded up
    # (drl / rw 0.766-0.779, mean 0.772, sd 0.004; drl / greedy 1.027-1.043, mean 1.034, sd 0.006)
    assert drl < 0.79 * rw, (drl, rw, greedy)
    assert drl < 1.06 * greedy, (drl, rw, greedy)
