"""Greedy-AoI and its genie-aided twin."""

from __future__ import annotations

from functools import cache
from itertools import permutations
from operator import mul

import numpy as np

from desim_uav.observation import Observation, PolicyContext
from policies.base import Policy, moves_toward


def assign(cost) -> list[int]:
    """Column assigned to each row minimising the total cost (rows <= columns).

    ``cost`` is an array or a list of lists. Exhaustive for up to 3 rows
    (cheaper than scipy's call overhead), where among equal totals the first
    permutation in lexicographic order wins; the Hungarian method (scipy's
    ``linear_sum_assignment``) beyond.
    """
    if len(cost) > 3:
        # rows <= columns: every row is assigned and scipy returns the rows in order, 0..n_rows - 1
        return _hungarian()(np.asarray(cost))[1].tolist()
    if isinstance(cost, np.ndarray):
        cost = cost.tolist()
    n_rows, n_cols = len(cost), len(cost[0])
    best, best_perm = np.inf, None
    if n_rows == 1:
        (r0,) = cost
        for perm in _perms(1, n_cols):
            c = r0[perm[0]]
            if c < best:
                best, best_perm = c, perm
    elif n_rows == 2:
        r0, r1 = cost
        for perm in _perms(2, n_cols):
            c = r0[perm[0]] + r1[perm[1]]
            if c < best:
                best, best_perm = c, perm
    else:
        r0, r1, r2 = cost
        for perm in _perms(3, n_cols):
            c = r0[perm[0]] + r1[perm[1]] + r2[perm[2]]
            if c < best:
                best, best_perm = c, perm
    return list(best_perm)


@cache
def _hungarian():
    """scipy's ``linear_sum_assignment``, imported on first use (large problems only; not at start-up)."""
    from scipy.optimize import linear_sum_assignment

    return linear_sum_assignment


_PERMS: dict[tuple[int, int], list[tuple[int, ...]]] = {}


def _perms(n_rows: int, n_cols: int) -> list[tuple[int, ...]]:
    key = (n_rows, n_cols)
    if key not in _PERMS:
        _PERMS[key] = list(permutations(range(n_cols), n_rows))
    return _PERMS[key]


class GreedyAoI(Policy):
    """Schedule the U devices with the largest expected AoI reduction A_d * P(active).

    P(active) is the observation's predicted probability, by default from the
    forward algorithm, the paper's predictor (``greedy@bayes`` or
    ``--predictor`` feed it another; ``greedy-blind`` is the same rule fed only
    the stationary law, which knows nothing of the current events). Devices with zero
    expected gain are not scheduled; equal scores go to the lower device index.
    The chosen devices are matched to UAVs by an assignment that minimises the
    summed squared link distance (transmit power grows with L^2 + h^2; an away
    UAV's link is the device's direct link to the BS), not by first-come order.
    Each UAV in service then moves one step toward its device.

    For small problems (U <= 3, D <= 64) the same rule runs in plain Python,
    which is several times faster than numpy on 10-element arrays; the two
    paths give the same action (tested).
    """

    name = "greedy"
    predictor = "fa"
    #: largest D for the plain-Python path
    LIST_LIMIT = 64

    def _reset(self, context: PolicyContext) -> None:
        sc = context.scenario
        self._U = context.n_uavs
        self._D = context.n_devices
        self._dev_cell = np.asarray(context.device_cell)
        self._dev_xy = np.asarray(context.device_xy, dtype=float)
        self._h_u2 = sc.uav.height_m**2
        self._bs_cost = (np.sum(self._dev_xy**2, axis=1) + sc.bs.height_m**2).tolist()
        self._lists = self._U <= 3 and self._D <= self.LIST_LIMIT
        self._origin = (context.cells - 1) / 2.0
        self._spacing = float(context.spacing_m)
        # per visited cell (_cell_info): its row of the link table, the same links as a list, its moves;
        # the table's row 0 is the BS link of an away UAV
        self._table = np.empty((context.cells**2 + 1, self._D))
        self._table[0] = self._bs_cost
        self._cells: dict[tuple[int, int], tuple[int, list[float], list[int]]] = {}

    # -- what "P(active)" is: overridden by the genie ---------------------------------
    def _activity(self, obs: Observation) -> np.ndarray:
        return obs.prob

    def _activity_list(self, obs: Observation) -> list:
        return obs.tolist("prob")

    # -- the rule ----------------------------------------------------------------------
    def _predict(self, obs: Observation, deterministic: bool) -> np.ndarray:
        if self._lists:
            score = list(map(mul, obs.tolist("aoi"), self._activity_list(obs)))
            # sorted() is stable: among equal scores the lower index comes first
            top = sorted(range(self._D), key=score.__getitem__, reverse=True)[: self._U]
            chosen = [d for d in top if score[d] > 0]
            if self._U == 2 and len(chosen) == 2:  # the paper's case: the two matchings compared directly
                return self._two(chosen, obs.tolist("uav_cell"), obs.tolist("away"))
        else:
            score = obs.aoi * self._activity(obs)
            top = np.argsort(-score, kind="stable")[: self._U]
            chosen = top.tolist()
            if chosen and not score[chosen[-1]] > 0:  # the last is the smallest: only then can any be 0
                chosen = [d for d, s in zip(chosen, score.take(top).tolist(), strict=True) if s > 0]
            if chosen:
                return self._matched(chosen, obs.tolist("uav_cell"), obs.tolist("away"))
        action = [[-1, 0] for _ in range(self._U)]
        if chosen:
            cells = obs.tolist("uav_cell")
            cost = self._cost(chosen, cells, obs.tolist("away"))
            if len(chosen) >= self._U:
                cols = assign(cost)
                pairs = [(u, chosen[cols[u]]) for u in range(self._U)]
            else:  # fewer devices than UAVs: give each device its best UAV
                rows = assign([list(c) for c in zip(*cost, strict=True)])
                pairs = [(rows[j], chosen[j]) for j in range(len(chosen))]
            for u, d in pairs:
                action[u][0] = d
                action[u][1] = self._move(cells[u], d)
        return np.array(action, dtype=np.int64)

    def _matched(self, chosen: list[int], cells, away) -> np.ndarray:
        """The numpy path's matching and moves (large D or U): the assignment on :meth:`_cost`'s matrix,
        gathered from a table of link rows and per-cell move lists that fill as the UAVs visit cells."""
        known, fill = self._cells.get, self._cell_info
        info = [known(c) or fill(c) for c in cells]
        cost = self._table.take([0 if a else i[0] for a, i in zip(away, info, strict=True)], 0).take(chosen, 1)
        if len(chosen) < self._U:  # fewer devices than UAVs: give each device its best UAV
            action = [[-1, 0] for _ in info]
            for u, d in zip(assign(cost.T), chosen, strict=True):
                action[u] = [d, info[u][2][d]]
            return np.array(action, dtype=np.int64)
        devs = [chosen[c] for c in assign(cost)]
        flat = [0] * (2 * self._U)  # (device, move) per UAV as one flat list: cheaper to turn into an array
        flat[0::2] = devs
        flat[1::2] = [i[2][d] for d, i in zip(devs, info, strict=True)]
        return np.array(flat, dtype=np.int64).reshape(self._U, 2)

    def _cell_info(self, cell) -> tuple[int, list[float], list[int]]:
        """For grid point ``cell``, filled on first use: the row of ``self._table`` that holds
        :meth:`_link_row` of ``cell``, the same links as a list, and :func:`move_toward` from
        ``cell`` to every device."""
        info = self._cells.get(cell)
        if info is None:
            i = len(self._cells) + 1
            links = self._link_row(cell)
            self._table[i] = links
            info = self._cells[cell] = (i, links, moves_toward(cell, self._dev_cell))
        return info

    def _two(self, chosen: list[int], cells, away) -> np.ndarray:
        """Two UAVs, two devices: what :func:`assign` on :meth:`_cost` gives (the same sums; a tie keeps
        the first device with the first UAV), without building the matrix."""
        r0 = self._bs_cost if away[0] else self._row(cells[0])
        r1 = self._bs_cost if away[1] else self._row(cells[1])
        a, b = chosen
        if r0[b] + r1[a] < r0[a] + r1[b]:
            a, b = b, a
        return np.array([[a, self._move(cells[0], a)], [b, self._move(cells[1], b)]], dtype=np.int64)

    def _row(self, cell) -> list[float]:
        return self._cell_info(cell)[1]

    def _cost(self, chosen: list[int], cells, away) -> list[list[float]]:
        """(U, len(chosen)) squared link lengths L^2 + h^2; the BS link for an away UAV."""
        bs = self._bs_cost
        cost = []
        for u in range(self._U):
            if away[u]:
                cost.append([bs[d] for d in chosen])
            else:
                row = self._row(cells[u])
                cost.append([row[d] for d in chosen])
        return cost

    def _link_row(self, cell) -> list[float]:
        """L^2 + h_u^2 from grid point ``cell`` to every device (memoised per cell)."""
        uxy = (np.asarray(cell, dtype=float) - self._origin) * self._spacing
        diff = self._dev_xy - uxy
        return (np.sum(diff * diff, axis=1) + self._h_u2).tolist()

    def _move(self, cell, d: int) -> int:
        """:func:`move_toward` from ``cell`` to device ``d``'s grid point (memoised per cell)."""
        return self._cell_info(cell)[2][d]


class BlindGreedyAoI(GreedyAoI):
    """Greedy-AoI fed the stationary law P(w_d = 1) only: blind to the current events (the no-learning yardstick)."""

    name = "greedy-blind"
    predictor = "stationary"


class GenieGreedy(GreedyAoI):
    """Greedy-AoI that knows the true activity W(t): it never schedules a silent device."""

    name = "genie"
    predictor = "stationary"  # it reads W(t) itself: no prediction is computed for it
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
