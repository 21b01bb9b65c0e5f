"""Potential-based reward shaping (``DqnConfig.shaping``; not in the paper, default 0: off).

Ng, Harada & Russell (1999): adding F(s, s') = gamma Phi(s') - Phi(s) to every reward leaves the
optimal policy of the discounted MDP unchanged, for any potential Phi. Here

    Phi(s) = -c (1/D) sum_d A_d            (c = ``shaping``; A_d read from the state vector)

so serving a device of age A, which lowers the mean age by (A - 1)/D, is paid c (A - 1)/D at once
instead of only through the bootstrapped future rewards; with c = 1/(1 - gamma_slot) that is the
discounted AoI it saves if it were never served again. Only the learner's targets see F: the
logged episode rewards and every evaluation use r(t) of eq. (reward_function) unchanged.

``shaping_position = c2`` (docs/MODEL.md L21) adds a second potential, on where the UAVs are:

    Phi_pos(s) = -c2 sum_{u in service} sum_d w_d L1(l_u, cell_d) / sum_d w_d,   w_d = A_d p_d

the Manhattan distance in cells from each UAV in service to the devices, weighted by the expected
age a service would remove (AoI times predicted activity, both from the state). Moving one cell
toward the devices that are worth serving is paid about c2 at once; the optimal policy is again
unchanged (the potential is a function of the state alone).
"""

from __future__ import annotations

import numpy as np


class Shaping:
    def __init__(self, coef: float, gamma: float, n_devices: int, a_max: int, position: float = 0.0,
                 n_uavs: int = 1, device_cells: np.ndarray | None = None, cells: int = 11):
        self.gamma = float(gamma)
        self.scale = -float(coef) * float(a_max) / float(n_devices)  # the state holds A_d / A_max
        self.d, self.u = int(n_devices), int(n_uavs)
        self.position = float(position)
        if self.position:
            # device cells and UAV positions are both index / (cells - 1) in the state: distances back in cells
            self.dev = np.asarray(device_cells, dtype=np.float64).reshape(self.d, 2)
            self.span = float(max(cells - 1, 1))

    def potential(self, obs: np.ndarray) -> float:
        phi = self.scale * float(obs[: self.d].sum(dtype=np.float64))
        if self.position:
            phi -= self.position * self.spread(obs)
        return phi

    def spread(self, obs: np.ndarray) -> float:
        """sum over UAVs in service of the (A_d p_d)-weighted mean Manhattan distance to the devices, in cells."""
        d, u = self.d, self.u
        w = obs[:d].astype(np.float64) * obs[d : 2 * d]
        total = w.sum()
        if total <= 0.0:
            return 0.0
        pos = obs[2 * d : 2 * d + 2 * u].astype(np.float64).reshape(u, 2)
        away = obs[2 * d + 3 * u : 2 * d + 4 * u] > 0.5
        dist = np.abs(self.dev[None] - pos[:, None]).sum(-1) * self.span  # (U, D) cells
        return float((dist[~away] @ w).sum() / total)

    def __call__(self, reward: float, obs: np.ndarray, next_obs: np.ndarray) -> float:
        """r + gamma Phi(s') - Phi(s)."""
        return reward + self.gamma * self.potential(next_obs) - self.potential(obs)
