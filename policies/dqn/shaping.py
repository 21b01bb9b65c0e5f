"""Potential-based reward shaping (``DqnConfig.shaping``; not in the paper, default 0: off).

Ng, Harada & Russell (1999): adding F(s, s') = gamma Phi(s') - Phi(s) to every reward leaves the
optimal policy of the discounted MDP unchanged, for any potential Phi. The gamma is the transition's
own discount (``policies/dqn/replay.py``: gamma on the step that completes a slot, 1 inside it). Here

    Phi(s) = -c (1/D) sum_d A_d            (c = ``shaping``; A_d read from the state vector)

so serving a device of age A, which lowers the mean age by (A - 1)/D, is paid c (A - 1)/D at once
instead of only through the bootstrapped future rewards; with c = 1/(1 - gamma_slot) that is the
discounted AoI it saves if it were never served again. (Inside a slot the ages of the state do not
change, so this F is 0 there.) Only the learner's targets see F: the
logged episode rewards and every evaluation use r(t) of eq. (reward_function) unchanged.

``shaping_position = c2`` (docs/MODEL.md L21) adds a second potential, on where the UAVs are:

    Phi_pos(s) = -c2 sum_{u in service} sum_d w_d L1(l_u, cell_d) / sum_d w_d,   w_d = A_d p_d

the Manhattan distance in cells from each UAV in service to the devices, weighted by the expected
age a service would remove (AoI times predicted activity, both from the state). Moving one cell
toward the devices that are worth serving is paid about c2 at once; the optimal policy is again
unchanged (the potential is a function of the state alone). The state shows a UAV that already
decided in this slot at its post-move cell (envs/features.py), so UAV u < U - 1's move is paid on
its own sub-step (discount 1), the last UAV's on the step that completes the slot.

``shaping_target = "top"`` pulls each UAV toward *one* device instead: as many devices with the
largest A_d p_d as there are UAVs in service (greedy-AoI's choice when no UAV is away), matched
to those UAVs by the assignment of least total distance; Phi_pos = -c2 x that total distance in cells.
"""

from __future__ import annotations

import numpy as np

from policies.greedy import assign


class Shaping:
    def __init__(self, coef: float, n_devices: int, a_max: int, position: float = 0.0,
                 n_uavs: int = 1, device_cells: np.ndarray | None = None, cells: int = 11, target: str = "mean"):
        self.scale = -float(coef) * float(a_max) / float(n_devices)  # the state holds A_d / A_max
        self.d, self.u = int(n_devices), int(n_uavs)
        self.position = float(position)
        self.target = target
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
        """The distance term of Phi_pos, in cells: ``target`` 'mean' (the module docstring) or 'top'."""
        d, u = self.d, self.u
        w = obs[:d].astype(np.float64) * obs[d : 2 * d]
        total = w.sum()
        if total <= 0.0:
            return 0.0
        pos = obs[2 * d : 2 * d + 2 * u].astype(np.float64).reshape(u, 2)
        away = obs[2 * d + 3 * u : 2 * d + 4 * u] > 0.5
        dist = np.abs(self.dev[None] - pos[:, None]).sum(-1)[~away] * self.span  # (UAVs in service, D) cells
        if self.target == "mean":
            return float((dist @ w).sum() / total)
        # 'top': the devices with the largest A_d p_d, one per UAV in service, matched to the UAVs by the
        # assignment of least total distance (greedy-AoI's choice, with Manhattan for squared distance)
        k = min(len(dist), int((w > 0).sum()))
        if k == 0:
            return 0.0
        top = np.argsort(-w, kind="stable")[:k]
        cost = dist[:, top]  # (UAVs, k): rows <= columns for assign() after a transpose if needed
        cost = cost if cost.shape[0] <= cost.shape[1] else cost.T
        cols = assign(cost.tolist())
        return float(sum(cost[i][j] for i, j in enumerate(cols)))

    def __call__(self, reward: float, obs: np.ndarray, next_obs: np.ndarray, discount: float) -> float:
        """r + discount Phi(s') - Phi(s)."""
        return reward + discount * self.potential(next_obs) - self.potential(obs)
