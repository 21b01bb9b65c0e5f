"""What a policy sees, and the shape of what it returns.

This module is the simulator's half of the policy interface; the other half,
the :class:`policies.base.Policy` base class, lives in ``policies`` (which
imports this module, never the other way round).

Action convention
-----------------
A policy returns an integer array of shape (U, 2): ``action[u, 0]`` is the
device UAV u schedules in this slot (alpha, ``-1`` for none) and
``action[u, 1]`` its move beta_u: 0 hover, 1 north, 2 south, 3 east, 4 west
(:data:`desim_uav.model.grid.MOVES`). For a UAV that is away recharging the
move is ignored and its scheduled device sends straight to the BS.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

NO_DEVICE = -1


class Observation:
    """The state of Sec. V-A.1 at the start of slot t, before the slot's actions.

    The simulator reuses one object per run and refreshes it every slot; the
    arrays are read-only and belong to the slot: copy what you want to keep.
    The UAV fields are built on first access in a slot, so a policy pays only
    for what it reads.

    Attributes
    ----------
    t : slot index.
    aoi : (D,) int, A_d(t-1), the AoI entering this slot.
    prob : (D,) float, the predictor's P(w_d(t) = 1 | what the BS has seen).
    uav_cell : (U, 2) int grid indices of the UAVs.
    uav_xy : (U, 2) float metres relative to the BS.
    battery : (U,) int battery quanta e_u.
    delta : (U,) int Delta_u: battery minus the quanta to reach the nearest depot.
    away : (U,) bool, True while a UAV flies home or charges.
    valid_moves : (U, 5) bool, the moves that keep each UAV on the grid.
    active : (D,) bool true activity W(t), or ``None``. Only policies whose
        ``privileged`` attribute is True receive it (the genie).
    """

    __slots__ = ("t", "aoi", "prob", "active", "_uav_source", "_cache")
    UAV_FIELDS = ("uav_cell", "uav_xy", "battery", "delta", "away", "valid_moves")

    def __init__(self, t, aoi, prob, active=None, uav_source=None, **uav_fields):
        self.t = t
        self.aoi = aoi
        self.prob = prob
        self.active = active
        self._uav_source = uav_source
        self._cache: dict[str, np.ndarray] = {}
        for k, v in uav_fields.items():
            if k not in self.UAV_FIELDS:
                raise TypeError(f"unknown observation field {k!r}")
            self._cache[k] = np.asarray(v)

    def _uav(self, key: str) -> np.ndarray:
        c = self._cache
        if key not in c:
            c[key] = self._uav_source(key)
        return c[key]

    def refresh(self, t: int, prob, active) -> None:
        """Start slot ``t`` (called by the controller)."""
        self.t = t
        self.prob = prob
        self.active = active
        self._cache.clear()

    def without_truth(self) -> Observation:
        """A copy with ``active`` removed (what a non-privileged policy gets)."""
        fields = {k: self._uav(k) for k in self.UAV_FIELDS if self._uav_source or k in self._cache}
        return Observation(self.t, self.aoi, self.prob, None, None, **fields)

    uav_cell = property(lambda self: self._uav("uav_cell"))
    uav_xy = property(lambda self: self._uav("uav_xy"))
    battery = property(lambda self: self._uav("battery"))
    delta = property(lambda self: self._uav("delta"))
    away = property(lambda self: self._uav("away"))
    valid_moves = property(lambda self: self._uav("valid_moves"))


@dataclass(frozen=True)
class PolicyContext:
    """What a policy may know about the world before the first slot (static).

    Attributes
    ----------
    n_devices, n_uavs, cells, spacing_m, a_max : sizes of the problem.
    device_xy : (D, 2) metres; device_cell : (D, 2) nearest grid indices.
    depots : (4, 2) corner depot grid indices.
    scenario : the full :class:`~desim_uav.scenario.Scenario`.
    """

    n_devices: int
    n_uavs: int
    cells: int
    spacing_m: float
    a_max: int
    device_xy: np.ndarray
    device_cell: np.ndarray
    depots: np.ndarray
    scenario: Any


class PolicyLike(Protocol):
    """The duck type the controller calls (Stable-Baselines3's ``predict`` convention)."""

    name: str
    privileged: bool

    def reset(self, seed: int | None = None, context: PolicyContext | None = None) -> None: ...

    def predict(
        self,
        observation: Observation,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]: ...
