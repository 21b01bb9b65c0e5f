"""Potential-based reward shaping (``update.shaping``; not in the paper, default 0: off).

Ng, Harada & Russell (1999): adding F(s, s') = gamma Phi(s') - Phi(s) to every reward leaves the
optimal policy of the discounted MDP unchanged, for any potential Phi. The gamma is the transition's
own discount (``policies/dqn/replay.py``: gamma on the step that completes a slot, 1 inside it). Here

    Phi(s) = -c (1/D) sum_d A_d            (c = ``shaping``; A_d read from the state vector)

so serving a device of age A, which lowers the mean age by (A - 1)/D, is paid c (A - 1)/D at once
instead of only through the bootstrapped future rewards; with c = 1/(1 - gamma_slot) that is the
discounted AoI it saves if it were never served again. (Inside a slot the ages of the state do not
change, so this F is 0 there.) Only the learner's targets see F: the
logged episode rewards and every evaluation use r(t) of eq. (reward_function) unchanged.
"""

from __future__ import annotations

import numpy as np

from desim_uav.envs.features import StateLayout
from policies.dqn.callbacks import Callback


class Shaping(Callback):
    def __init__(self, coef: float, layout: StateLayout, a_max: int):
        self.scale = -float(coef) * float(a_max) / float(layout.n_devices)  # the state holds A_d / A_max
        self.aoi = layout.aoi

    def potential(self, obs: np.ndarray) -> float:
        return self.scale * float(obs[self.aoi].sum(dtype=np.float64))

    def __call__(self, reward: float, obs: np.ndarray, next_obs: np.ndarray, discount: float) -> float:
        """r + discount Phi(s') - Phi(s)."""
        return reward + discount * self.potential(next_obs) - self.potential(obs)

    def device_terms(self, obs: np.ndarray, next_obs: np.ndarray, discount: float) -> np.ndarray:
        """F split over the devices (Phi is a sum over them): (D,), summing to F (reward decomposition)."""
        aoi = self.aoi
        return self.scale * (discount * next_obs[aoi].astype(np.float64) - obs[aoi])

    def learner_reward(self, reward, parts, obs, next_obs, discount):
        if parts is not None:
            parts = parts.copy()
            parts[:-1] += self.device_terms(obs, next_obs, discount)
        return self(reward, obs, next_obs, discount), parts
