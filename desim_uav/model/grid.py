"""The grid world: points, moves and depots (Sec. II and eq. (directions))."""

from __future__ import annotations

import numpy as np

HOVER, NORTH, SOUTH, EAST, WEST = 0, 1, 2, 3, 4
MOVE_NAMES = ("hover", "north", "south", "east", "west")
#: Cell offsets (dx, dy) of each move beta_u, eq. (directions): north is +y, east is +x.
MOVES = np.array([(0, 0), (0, 1), (0, -1), (1, 0), (-1, 0)], dtype=np.int64)
_STEPS = [(int(dx), int(dy)) for dx, dy in MOVES]  # the same offsets as Python ints, for one move at a time


def slot_duration_s(spacing_m: float, speed_mps: float) -> float:
    """tau = L_g / v_u, the time to fly between neighbouring grid points (Sec. II)."""
    return spacing_m / speed_mps


def cell_to_xy(cell: np.ndarray, cells: int, spacing_m: float) -> np.ndarray:
    """Metres relative to the BS of integer grid indices ``cell`` (..., 2); BS at the centre."""
    return (np.asarray(cell, dtype=float) - (cells - 1) / 2.0) * spacing_m


def xy_to_cell(xy: np.ndarray, cells: int, spacing_m: float) -> np.ndarray:
    """The nearest grid indices of positions ``xy`` (..., 2) in metres, clipped to the grid."""
    idx = np.rint(np.asarray(xy, dtype=float) / spacing_m + (cells - 1) / 2.0).astype(np.int64)
    return np.clip(idx, 0, cells - 1)


def apply_move(cell: tuple[int, int], move: int, cells: int) -> tuple[tuple[int, int], bool]:
    """l_u(t+1) of eq. (directions) on grid indices; returns (new cell, stayed on grid)."""
    dx, dy = _STEPS[move]
    x, y = cell[0] + dx, cell[1] + dy
    if 0 <= x < cells and 0 <= y < cells:
        return (x, y), True
    return cell, False


def depot_cells(cells: int) -> np.ndarray:
    """The four corner depots, shape (4, 2): SW, SE, NE, NW."""
    m = cells - 1
    return np.array([(0, 0), (m, 0), (m, m), (0, m)], dtype=np.int64)


def steps_to_nearest_depot(cell: tuple[int, int], cells: int) -> int:
    """Grid steps (N/S/E/W moves) from ``cell`` to its nearest corner depot."""
    m = cells - 1
    x, y = cell
    return min(x, m - x) + min(y, m - y)


def path_to_nearest_depot(cell: tuple[int, int], cells: int) -> list[tuple[int, int]]:
    """The cells visited on the way to the nearest depot, x first, ending at the depot."""
    m = cells - 1
    x, y = cell
    tx = 0 if x <= m - x else m
    ty = 0 if y <= m - y else m
    path = []
    while x != tx:
        x += 1 if tx > x else -1
        path.append((x, y))
    while y != ty:
        y += 1 if ty > y else -1
        path.append((x, y))
    return path


def valid_move_mask(cell: tuple[int, int], cells: int) -> np.ndarray:
    """Boolean (5,) mask of the moves that keep a UAV at ``cell`` on the grid."""
    x, y = cell
    m = cells - 1
    return np.array([True, y < m, y > 0, x < m, x > 0])
