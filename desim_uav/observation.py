"""What a policy sees, and the shape of what it returns.

The policy interface that takes these is :class:`desim_uav.policy.Policy`.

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
from typing import Any

import numpy as np

NO_DEVICE = -1


_MISSING = object()


class Observation:
    """The state of Sec. V-A.1 at the start of slot t, before the slot's actions.

    The simulator reuses one object per run and refreshes it every slot; the
    arrays are read-only and belong to the slot: copy what you want to keep.
    Every field except ``t`` is built on first access in a slot, so a policy
    pays only for what it reads. :meth:`tolist` gives the same fields as plain
    Python lists, which is what a pure-Python policy wants for small D.

    Attributes
    ----------
    t : slot index.
    aoi : (D,) int, A_d(t-1), the AoI entering this slot.
    prob : (D,) float, the predictor's P(w_d(t) = 1 | what the BS has seen).
    uav_cell : (U, 2) int grid indices of the UAVs.
    uav_xy : (U, 2) float metres relative to the BS.
    battery : (U,) int battery quanta e_u.
    delta : (U,) int Delta_u: battery minus the quanta needed to reach the nearest depot.
    away : (U,) bool, True while a UAV flies home or charges.
    valid_moves : (U, 5) bool, the moves that keep each UAV on the grid.
    active : (D,) bool true activity W(t), or ``None``. Only policies whose
        ``privileged`` attribute is True receive it (the genie).

    Parameters
    ----------
    t, aoi, prob, active, **uav_fields : the fields, given directly.
    source : the simulator's live view: ``source.field(key)`` builds the numpy
        field ``key`` of the current slot and ``source.values(key)`` the same
        as a list. Fields given directly take precedence.
    truth : with a ``source``, whether ``active`` comes from it (False: ``None``).
    """

    __slots__ = ("t", "_fixed", "_source", "_cache", "_lists")
    FIELDS = ("aoi", "prob", "active")
    UAV_FIELDS = ("uav_cell", "uav_xy", "battery", "delta", "away", "valid_moves")

    def __init__(self, t, aoi=None, prob=None, active=None, *, source=None, truth=True, **uav_fields):
        self.t = t
        self._source = source
        self._cache: dict[str, Any] = {}
        self._lists: dict[str, Any] = {}
        fixed: dict[str, Any] = {}
        if aoi is not None:
            fixed["aoi"] = aoi
        if prob is not None:
            fixed["prob"] = prob
        if active is not None or source is None or not truth:
            fixed["active"] = active
        for k, v in uav_fields.items():
            if k not in self.UAV_FIELDS:
                raise TypeError(f"unknown observation field {k!r}")
            fixed[k] = np.asarray(v)
        self._fixed = fixed

    def _get(self, key: str):
        v = self._fixed.get(key, _MISSING)
        if v is _MISSING:
            v = self._cache.get(key, _MISSING)
            if v is _MISSING:
                if self._source is not None:
                    v = self._source.field(key)
                else:
                    raise AttributeError(f"this observation has no {key!r}")
                self._cache[key] = v
        return v

    def tolist(self, key: str):
        """Field ``key`` as (nested) Python lists, or ``None`` for a missing ``active``.

        ``uav_cell`` comes as a list of ``(x, y)`` tuples. The lists belong to
        the slot, like the arrays: read them, do not modify them.
        """
        v = self._lists.get(key, _MISSING)
        if v is _MISSING:
            if self._source is not None and key not in self._fixed:
                v = self._source.values(key)
            else:
                arr = self._get(key)
                v = None if arr is None else np.asarray(arr).tolist()
                if key == "uav_cell":
                    v = [tuple(c) for c in v]
            self._lists[key] = v
        return v

    def refresh(self, t: int) -> None:
        """Start slot ``t`` (called by the controller)."""
        self.t = t
        self._cache.clear()
        self._lists.clear()

    def without_truth(self) -> Observation:
        """A copy with ``active`` removed (what a non-privileged policy gets)."""
        fields = {}
        for k in self.UAV_FIELDS:
            if self._source is not None or k in self._fixed:
                fields[k] = self._get(k)
        return Observation(self.t, self.aoi, self.prob, None, **fields)

    aoi = property(lambda self: self._get("aoi"))
    prob = property(lambda self: self._get("prob"))
    active = property(lambda self: self._get("active"))
    uav_cell = property(lambda self: self._get("uav_cell"))
    uav_xy = property(lambda self: self._get("uav_xy"))
    battery = property(lambda self: self._get("battery"))
    delta = property(lambda self: self._get("delta"))
    away = property(lambda self: self._get("away"))
    valid_moves = property(lambda self: self._get("valid_moves"))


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
