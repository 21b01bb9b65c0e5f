"""Greedy-AoI and its genie-aided twin."""

from __future__ import annotations

from itertools import permutations
from operator import mul

import numpy as np
from scipy.optimize import linear_sum_assignment

from desim_uav.observation import Observation, PolicyContext
from policies.base import Policy, move_toward
from policies.registry import register


def assign(cost: np.ndarray) -> list[int]:
    """Column assigned to each row minimising the total cost (rows <= columns).

    Exhaustive for up to 3 rows (cheaper than scipy's call overhead), the
    Hungarian method (scipy's ``linear_sum_assignment``) beyond. Among equal
    totals the first permutation in lexicographic order wins.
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


def best_assignment(cost: list[list[float]], unique: bool = False) -> tuple[int, ...] | None:
    """:func:`assign` for up to 3 rows, on a list-of-lists cost (the same sums, the same winner).

    With ``unique=True`` it returns ``None`` unless the optimum is unique: a
    unique optimum does not depend on the order of the columns, which is what
    lets :class:`GreedyAoI` skip ``np.argpartition``'s order. The totals are
    summed row by row from the first, as ``sum`` does in :func:`assign`.
    """
    n_rows, n_cols = len(cost), len(cost[0])
    best, best_perm, tie = np.inf, None, False
    perms = _perms(n_rows, n_cols)
    if n_rows == 1:
        r0 = cost[0]
        totals = [r0[i] for i, in perms]
    elif n_rows == 2:
        r0, r1 = cost
        totals = [r0[i] + r1[j] for i, j in perms]
    else:
        r0, r1, r2 = cost
        totals = [r0[i] + r1[j] + r2[k] for i, j, k in perms]
    for perm, c in zip(perms, totals, strict=True):
        if c < best:
            best, best_perm, tie = c, perm, False
        elif c == best:
            tie = True
    return None if tie and unique else best_perm


_PERMS: dict[tuple[int, int], list[tuple[int, ...]]] = {}


def _perms(n_rows: int, n_cols: int) -> list[tuple[int, ...]]:
    key = (n_rows, n_cols)
    if key not in _PERMS:
        _PERMS[key] = list(permutations(range(n_cols), n_rows))
    return _PERMS[key]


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

    The top-U devices are those of ``np.argpartition`` and ties in the
    assignment go to the first permutation in its order (:meth:`_predict_arrays`,
    the reference). For U <= 3 and small D, :meth:`_predict_lists` computes
    the same action in plain Python.
    """

    #: largest D for the plain-Python path
    LIST_LIMIT = 64

    def _reset(self, context: PolicyContext) -> None:
        sc = context.scenario
        self._U = context.n_uavs
        self._D = context.n_devices
        self._dev_cell = np.asarray(context.device_cell)
        self._dev_xy = np.asarray(context.device_xy, dtype=float)
        self._h_u2 = sc.uav.height_m**2
        self._bs_cost = np.sum(self._dev_xy**2, axis=1) + sc.bs.height_m**2
        self._lists = self._U <= 3 and self._D <= self.LIST_LIMIT
        self._dev_cell_l = [tuple(c) for c in self._dev_cell.tolist()]
        self._dev_xy_l = [tuple(c) for c in self._dev_xy.tolist()]
        self._bs_cost_l = self._bs_cost.tolist()
        self._origin = (context.cells - 1) / 2.0
        self._spacing = float(context.spacing_m)
        self._links: dict[tuple[int, int], list[float]] = {}
        self._moves: dict[tuple[tuple[int, int], int], int] = {}

    def _activity(self, obs: Observation) -> np.ndarray:
        return obs.prob

    def _activity_list(self, obs: Observation) -> list:
        return obs.tolist("prob")

    def _predict(self, obs: Observation, deterministic: bool) -> np.ndarray:
        if self._lists:
            return self._predict_lists(obs)
        return self._predict_arrays(obs)

    def _predict_arrays(self, obs: Observation) -> np.ndarray:
        """The reference computation, in numpy."""
        U, D = self._U, self._D
        score = obs.aoi * self._activity(obs)
        k = min(U, D)
        top = np.argpartition(score, D - k)[D - k :] if k < D else np.arange(D)
        chosen = [d for d, s in zip(top.tolist(), score[top].tolist(), strict=True) if s > 0]
        action = [[-1, 0] for _ in range(U)]
        if chosen:
            cells = obs.tolist("uav_cell")
            # (U, len(chosen)) L^2 + h^2, the BS link for an away UAV (per-cell rows, memoised)
            cost = np.array(self._cost_lists(chosen, cells, obs.tolist("away")))
            if len(chosen) >= U:
                cols = assign(cost)
                pairs = [(u, chosen[cols[u]]) for u in range(U)]
            else:  # fewer devices than UAVs: give each device its best UAV
                rows = assign(cost.T)
                pairs = [(rows[j], chosen[j]) for j in range(len(chosen))]
            for u, d in pairs:
                action[u][0] = d
                action[u][1] = self._move(cells[u], d)
        return np.array(action, dtype=np.int64).reshape(U, 2)

    def _predict_lists(self, obs: Observation) -> np.ndarray:
        """:meth:`_predict_arrays` in plain Python (U <= 3), asking numpy only for argpartition's order.

        The order of the top-U devices matters only through ties: at the
        top-U boundary (which device is kept) and between assignments of equal
        cost (the first in permutation order wins). Without such a tie any
        order gives the reference's action; with one, the order is taken from
        ``np.argpartition`` exactly as the reference does.
        """
        U, D = self._U, self._D
        score = list(map(mul, obs.tolist("aoi"), self._activity_list(obs)))
        k = U if U < D else D
        exact = True
        if k < D:
            order = sorted(range(D), key=score.__getitem__, reverse=True)
            kth = score[order[k - 1]]
            if kth > 0 and kth == score[order[k]]:
                top = self._argpartition_top(score, k)  # a tie at the boundary
            else:
                top, exact = order[:k], False
        else:
            top = range(D)
        chosen = [d for d in top if score[d] > 0]
        action = [[-1, 0] for _ in range(U)]
        if chosen:
            cells = obs.tolist("uav_cell")
            cost = self._cost_lists(chosen, cells, obs.tolist("away"))
            fewer = len(chosen) < U  # fewer devices than UAVs: give each device its best UAV
            perm = best_assignment([list(c) for c in zip(*cost, strict=True)] if fewer else cost, unique=not exact)
            if perm is None:  # equal-cost assignments: the order decides, take the reference's
                top = self._argpartition_top(score, k)
                chosen = [d for d in top if score[d] > 0]
                cost = self._cost_lists(chosen, cells, obs.tolist("away"))
                perm = best_assignment([list(c) for c in zip(*cost, strict=True)] if fewer else cost)
            if fewer:
                pairs = [(perm[j], chosen[j]) for j in range(len(chosen))]
            else:
                pairs = [(u, chosen[perm[u]]) for u in range(U)]
            for u, d in pairs:
                action[u][0] = d
                action[u][1] = self._move(cells[u], d)
        return np.array(action, dtype=np.int64)

    def _argpartition_top(self, score: list, k: int) -> list[int]:
        """The reference's top-k devices, in np.argpartition's order (dtype as in obs.aoi * prob)."""
        D = self._D
        return np.argpartition(np.array(score), D - k)[D - k :].tolist()

    def _cost_lists(self, chosen: list[int], cells, away) -> list[list[float]]:
        """(U, len(chosen)) squared link lengths L^2 + h^2; the BS link for an away UAV."""
        bs, links = self._bs_cost_l, self._links
        cost = []
        for u in range(self._U):
            if away[u]:
                cost.append([bs[d] for d in chosen])
            else:
                row = links.get(cells[u])
                if row is None:
                    row = links[cells[u]] = self._link_row(cells[u])
                cost.append([row[d] for d in chosen])
        return cost

    def _link_row(self, cell) -> list[float]:
        """L^2 + h^2 from grid point ``cell`` to every device (as the reference computes it)."""
        o, sp, h2 = self._origin, self._spacing, self._h_u2
        ux, uy = (cell[0] - o) * sp, (cell[1] - o) * sp
        row = []
        for x, y in self._dev_xy_l:
            dx, dy = x - ux, y - uy
            row.append(dx * dx + dy * dy + h2)
        return row

    def _move(self, cell, d: int) -> int:
        """:func:`move_toward` from ``cell`` to device ``d``'s grid point, memoised."""
        key = (cell, d)
        mv = self._moves.get(key)
        if mv is None:
            mv = self._moves[key] = move_toward(cell, self._dev_cell_l[d])
        return mv


@register("genie")
class GenieGreedy(GreedyAoI):
    """Greedy-AoI that knows the true activity W(t): it never schedules a silent device."""

    privileged = True

    def _activity(self, obs: Observation) -> np.ndarray:
        if obs.active is None:
            raise RuntimeError("genie needs observation.active; the simulator gives it to privileged policies")
        return obs.active

    def _activity_list(self, obs: Observation) -> list:
        active = obs.tolist("active")
        if active is None:
            self._activity(obs)  # raises
        return active
