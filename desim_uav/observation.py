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


@dataclass
class Observation:
    """The state of Sec. V-A.1 at the start of slot t, before the slot's actions.

    The simulator reuses one object and refreshes its arrays in place every
    slot, and the arrays are read-only views: copy what you want to keep.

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

    t: int
    aoi: np.ndarray
    prob: np.ndarray
    uav_cell: np.ndarray
    uav_xy: np.ndarray
    battery: np.ndarray
    delta: np.ndarray
    away: np.ndarray
    valid_moves: np.ndarray
    active: np.ndarray | None = None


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
