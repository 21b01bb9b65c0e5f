"""TDMA: round-robin scheduling, each UAV flying a fixed tour over its share of the devices."""

from __future__ import annotations

import math

import numpy as np

from desim_uav.observation import Observation, PolicyContext
from policies.base import Policy, move_toward


def split_by_angle(device_xy: np.ndarray, n_uavs: int) -> list[list[int]]:
    """Devices sorted by bearing from the BS and cut into ``n_uavs`` contiguous sectors.

    Sector sizes differ by at most one, so with U | D every UAV owns D / U devices.
    """
    order = np.argsort(np.arctan2(device_xy[:, 1], device_xy[:, 0]), kind="stable")
    return [list(map(int, part)) for part in np.array_split(order, n_uavs)]


def tour(cells: np.ndarray, devices: list[int]) -> list[int]:
    """A closed tour over ``devices`` by Manhattan distance, with networkx (Christofides).

    Returned as the devices in visiting order, starting from the first device.
    """
    if len(devices) <= 2:
        return list(devices)
    import networkx as nx  # here, not at start-up: only TDMA's tour needs it

    g = nx.Graph()
    for i, a in enumerate(devices):
        for b in devices[i + 1 :]:
            w = int(np.abs(cells[a] - cells[b]).sum())
            g.add_edge(a, b, weight=w)
    method = nx.approximation.christofides if len(devices) <= 60 else nx.approximation.greedy_tsp
    cycle = nx.approximation.traveling_salesman_problem(g, cycle=True, method=method)
    seen: list[int] = []
    for node in cycle:
        if node not in seen:
            seen.append(node)
    k = seen.index(devices[0])
    return seen[k:] + seen[:k]


class Tdma(Policy):
    """Round robin: in slot t UAV u schedules the (t mod n_u)-th device of its tour.

    The shares come from :func:`split_by_angle` and the tours from :func:`tour`.
    The flight is decoupled from the schedule: each UAV flies toward the next
    waypoint of its tour, one grid step per slot, and moves on when it gets
    there. The schedule ignores the traffic, which is what makes TDMA fair and
    wasteful (Sec. I).
    """

    name = "tdma"
    predictor = "stationary"  # it reads no prediction: none is computed for it

    def _reset(self, context: PolicyContext) -> None:
        shares = split_by_angle(np.asarray(context.device_xy), context.n_uavs)
        cells = np.asarray(context.device_cell)
        self._tours = [tour(cells, s) for s in shares]
        self._waypoints = [[tuple(int(c) for c in cells[d]) for d in t] for t in self._tours]
        self._next = [0] * context.n_uavs

    def _predict(self, obs: Observation, deterministic: bool) -> np.ndarray:
        t = obs.t
        action = []
        for u, cell in enumerate(obs.tolist("uav_cell")):
            devs = self._tours[u]
            if not devs:
                action.append([-1, 0])
                continue
            cell = (int(cell[0]), int(cell[1]))
            wps = self._waypoints[u]
            if cell == wps[self._next[u]]:
                self._next[u] = (self._next[u] + 1) % len(wps)
            action.append([devs[t % len(devs)], move_toward(cell, wps[self._next[u]])])
        return np.array(action, dtype=np.int64).reshape(len(self._tours), 2)


def tdma_period(n_devices: int, n_uavs: int) -> int:
    """Slots between two services of a device under TDMA, ceil(D / U)."""
    return math.ceil(n_devices / n_uavs)
