"""Helpers for writing policies: the interface itself is :class:`desim_uav.policy.Policy`
(re-exported here), where the simulation core sees it."""

from __future__ import annotations

import numpy as np

from desim_uav.model.grid import EAST, HOVER, NORTH, SOUTH, WEST
from desim_uav.observation import NO_DEVICE
from desim_uav.policy import Policy

__all__ = ["Policy", "empty_action", "move_toward", "moves_toward"]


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
