"""The common policy interface (Stable-Baselines3's ``predict`` convention).

Every policy answers::

    action, state = policy.predict(observation, state=None, episode_start=None,
                                   deterministic=False)

where ``observation`` is a :class:`desim_uav.observation.Observation` and
``action`` an int array of shape (U, 2): the device each UAV schedules
(``-1`` for none) and its move (0 hover, 1 north, 2 south, 3 east, 4 west).
``reset(seed, context)`` is called before the first slot with the static
:class:`desim_uav.observation.PolicyContext`.

Subclasses override the private hooks :meth:`Policy._reset` and
:meth:`Policy._predict`, never the public methods. A policy that sets
``privileged = True`` receives the true activity in ``observation.active``;
every other policy gets ``None`` there.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from desim_uav.model.grid import EAST, HOVER, NORTH, SOUTH, WEST
from desim_uav.observation import NO_DEVICE, Observation, PolicyContext
from desim_uav.streams import stream


class Policy:
    """Base class of every scheduling-and-trajectory policy."""

    #: registry name (policies/registry.py)
    name: str = "policy"
    #: the traffic predictor that feeds ``prob`` unless the caller names one; None: the scenario's
    predictor: str | None = None
    #: whether the policy may see the true activity W(t) (the genie)
    privileged: bool = False

    def __init__(self) -> None:
        self.context: PolicyContext | None = None
        self.rng: np.random.Generator = stream(0, "policy")

    def reset(self, seed: int | None = None, context: PolicyContext | None = None) -> None:
        """Start a new run: reseed the policy's own stream and take the static context."""
        if context is not None:
            self.context = context
        if self.context is None:
            raise ValueError(f"{self.name}: the first reset() needs a PolicyContext")
        self.rng = stream(0 if seed is None else int(seed), "policy")
        self._reset(self.context)

    def predict(
        self,
        observation: Observation,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """The (U, 2) action for this slot, and ``state`` unchanged (policies here are memoryless)."""
        if not self.privileged and observation.active is not None:
            observation = observation.without_truth()
        return self._predict(observation, deterministic), state

    # -- hooks -----------------------------------------------------------------------
    def _reset(self, context: PolicyContext) -> None:
        """Prepare for a run (override)."""

    def _predict(self, obs: Observation, deterministic: bool) -> np.ndarray:
        raise NotImplementedError


def move_toward(cell, target) -> int:
    """The move that takes one grid step from ``cell`` toward ``target`` (hover when there).

    The axis with the larger gap goes first; x on a tie.
    """
    dx = int(target[0]) - int(cell[0])
    dy = int(target[1]) - int(cell[1])
    if dx == 0 and dy == 0:
        return HOVER
    if abs(dx) >= abs(dy):
        return EAST if dx > 0 else WEST
    return NORTH if dy > 0 else SOUTH


def moves_toward(cell, targets: np.ndarray) -> list[int]:
    """:func:`move_toward` from ``cell`` to each row of ``targets`` (N, 2), as a list."""
    dx = targets[:, 0] - int(cell[0])
    dy = targets[:, 1] - int(cell[1])
    moves = np.where(np.abs(dx) >= np.abs(dy), np.where(dx > 0, EAST, WEST), np.where(dy > 0, NORTH, SOUTH))
    moves[(dx == 0) & (dy == 0)] = HOVER
    return moves.tolist()


def empty_action(n_uavs: int) -> np.ndarray:
    """(U, 2) action that schedules nobody and hovers."""
    a = np.zeros((n_uavs, 2), dtype=np.int64)
    a[:, 0] = NO_DEVICE
    return a
