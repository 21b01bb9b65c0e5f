"""Greedy-AoI and its genie-aided twin."""

from __future__ import annotations

from itertools import permutations

import numpy as np
from scipy.optimize import linear_sum_assignment

from desim_uav.observation import Observation, PolicyContext
from policies.base import Policy, move_toward
from policies.registry import register


def assign(cost: np.ndarray) -> list[int]:
    """Column assigned to each row minimising the total cost (rows <= columns).

    Exhaustive for up to 3 rows (cheaper than scipy's call overhead), the
    Hungarian method (scipy's ``linear_sum_assignment``) beyond.
    """
    n_rows, n_cols = cost.shape
    if n_rows <= 3:
        best, best_perm = np.inf, None
        rows = range(n_rows)
        for perm in permutations(range(n_cols), n_rows):
            c = sum(cost[r, perm[r]] for r in rows)
            if c < best:
                best, best_perm = c, perm
        return list(best_perm)
    r, c = linear_sum_assignment(cost)
    out = [0] * n_rows
    for i, j in zip(r, c, strict=True):
        out[i] = int(j)
    return out


@register("greedy")
class GreedyAoI(Policy):
    """Schedule the U devices with the largest expected AoI reduction A_d * P(active).

    P(active) is the observation's predicted probability (the stationary
    activity until the traffic predictors exist). Devices with zero expected
    gain are not scheduled. The chosen devices are matched to UAVs by an
    assignment that minimises the summed squared link distance (transmit power
    grows with L^2 + h^2; an away UAV's link is the device's direct link to the
    BS), not by first-come order. Each UAV in service then moves one step
    toward its device.
    """

    def _reset(self, context: PolicyContext) -> None:
        sc = context.scenario
        self._U = context.n_uavs
        self._D = context.n_devices
        self._dev_cell = np.asarray(context.device_cell)
        self._dev_xy = np.asarray(context.device_xy, dtype=float)
        self._h_u2 = sc.uav.height_m**2
        self._bs_cost = np.sum(self._dev_xy**2, axis=1) + sc.bs.height_m**2

    def _activity(self, obs: Observation) -> np.ndarray:
        return obs.prob

    def _predict(self, obs: Observation, deterministic: bool) -> np.ndarray:
        U, D = self._U, self._D
        score = obs.aoi * self._activity(obs)
        k = min(U, D)
        top = np.argpartition(score, D - k)[D - k :] if k < D else np.arange(D)
        chosen = [int(d) for d in top if score[d] > 0]
        action = np.zeros((U, 2), dtype=np.int64)
        action[:, 0] = -1
        if chosen:
            cells = obs.uav_xy
            cost = np.empty((U, len(chosen)))
            for u in range(U):
                if obs.away[u]:
                    cost[u] = self._bs_cost[chosen]
                else:
                    diff = self._dev_xy[chosen] - cells[u]
                    cost[u] = np.sum(diff * diff, axis=1) + self._h_u2
            if len(chosen) >= U:
                cols = assign(cost)
                pairs = [(u, chosen[cols[u]]) for u in range(U)]
            else:  # fewer devices than UAVs: give each device its best UAV
                rows = assign(cost.T)
                pairs = [(rows[j], chosen[j]) for j in range(len(chosen))]
            for u, d in pairs:
                action[u, 0] = d
                action[u, 1] = move_toward(obs.uav_cell[u], self._dev_cell[d])
        return action


@register("genie")
class GenieGreedy(GreedyAoI):
    """Greedy-AoI that knows the true activity W(t): it never schedules a silent device."""

    privileged = True

    def _activity(self, obs: Observation) -> np.ndarray:
        if obs.active is None:
            raise RuntimeError("genie needs observation.active; the simulator gives it to privileged policies")
        return obs.active
