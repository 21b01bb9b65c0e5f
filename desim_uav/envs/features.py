"""The MDP's state and action encodings (Sec. V-A), shared by the Gymnasium and PettingZoo adapters.

State (all in [0, 1], float32), for D devices and U UAVs:

====================  =====  ==============================================
AoI A_d(t-1) / A_max    D    i) the AoI vector
predicted activity      D    iv) the predictor's P(w_d(t) = 1) (LSTM: 0/1 if binary)
UAV grid position      2U    ii) l_u, as grid index / (cells - 1)
Delta_u / e_max         U    iii) energy left beyond the trip to the nearest depot
away                    U    1 while a UAV flies home or charges
deciding UAV            U    one-hot of the UAV whose action comes next (zeros in ``state()``)
taken                   D    devices already scheduled in this slot by earlier UAVs
====================  =====  ==============================================

Action: one integer a in [0, 5 (D + 1)): device ``a // 5 - 1`` (-1: nobody) and
move ``a % 5`` (0 hover, 1 north, 2 south, 3 east, 4 west). A slot takes U
such actions, one per UAV in turn, so the action space grows as 5 (D + 1)
instead of (5 (D + 1))^U.
"""

from __future__ import annotations

import numpy as np


def n_actions(n_devices: int) -> int:
    return 5 * (n_devices + 1)


def decode(action: int) -> tuple[int, int]:
    """(device or -1, move) of a discrete action."""
    a = int(action)
    return a // 5 - 1, a % 5


def encode_action(device: int, move: int) -> int:
    return 5 * (int(device) + 1) + int(move)


def state_size(n_devices: int, n_uavs: int) -> int:
    return 3 * n_devices + 5 * n_uavs


def encode(obs, a_max: int, cells: int, battery_quanta: int, turn: int | None, taken) -> np.ndarray:
    """The float32 state vector of the table above; ``turn`` None gives the global view."""
    out = encode_shared(obs, a_max, cells, battery_quanta)
    return with_turn(out, len(obs.tolist("aoi")), len(obs.tolist("uav_cell")), turn, taken)


def with_turn(shared: np.ndarray, d: int, u: int, turn: int | None, taken) -> np.ndarray:
    """A copy of the slot's shared state with the deciding-UAV and taken blocks filled in."""
    out = shared.copy()
    o = 2 * d + 4 * u
    if turn is not None:
        out[o + turn] = 1.0
    o += u
    for dev in taken:
        out[o + dev] = 1.0
    return out


def encode_shared(obs, a_max: int, cells: int, battery_quanta: int) -> np.ndarray:
    """The state without the per-decision blocks (deciding UAV, taken), computed once per slot."""
    d = len(obs.tolist("aoi"))
    u = len(obs.tolist("uav_cell"))
    out = np.zeros(state_size(d, u), dtype=np.float32)
    out[:d] = obs.aoi / a_max
    out[d : 2 * d] = np.clip(obs.prob, 0.0, 1.0)
    o = 2 * d
    out[o : o + 2 * u] = (obs.uav_cell / max(cells - 1, 1)).ravel()
    o += 2 * u
    out[o : o + u] = np.clip(obs.delta / battery_quanta, 0.0, 1.0)
    o += u
    out[o : o + u] = obs.away
    return out


def action_mask(obs, turn: int, taken, n_devices: int) -> np.ndarray:
    """(5 (D + 1),) int8: 1 for the actions UAV ``turn`` may take now.

    Devices already taken this slot are masked; so are moves off the grid; a
    UAV that is away may only 'hover' (its move is ignored, its device sends
    straight to the BS).
    """
    moves = np.array(obs.valid_moves[turn], dtype=bool)
    if obs.away[turn]:
        moves = np.array([True, False, False, False, False])
    devices = np.ones(n_devices + 1, dtype=bool)
    for dev in taken:
        devices[dev + 1] = False
    return (devices[:, None] & moves[None, :]).ravel().astype(np.int8)
