"""The MDP's state and action encodings (Sec. V-A), shared by the Gymnasium and PettingZoo adapters.

State (all in [0, 1], float32), for D devices and U UAVs:

====================  =====  ==============================================
AoI A_d(t-1) / A_max    D    i) the AoI vector
predicted activity      D    iv) the predictor's P(w_d(t) = 1) (LSTM: 0/1 if binary)
UAV grid position      2U    ii) l_u, as grid index / (cells - 1); after its move this slot
                                 for the UAVs that already decided (see below)
Delta_u / e_max         U    iii) energy left beyond the trip to the nearest depot
away                    U    1 while a UAV flies home or charges
deciding UAV            U    one-hot of the UAV whose action comes next (zeros in ``state()``)
taken                   D    devices already scheduled in this slot by earlier UAVs
====================  =====  ==============================================

Action: one integer a in [0, 5 (D + 1)): device ``a // 5 - 1`` (-1: nobody) and
move ``a % 5`` (0 hover, 1 north, 2 south, 3 east, 4 west). A slot takes U
such actions, one per UAV in turn, so the action space grows as 5 (D + 1)
instead of (5 (D + 1))^U.

Inside a slot (docs/MODEL.md#action-space), the state UAV u > 0 decides in shows UAVs
0..u-1 at the cells their chosen moves take them to, by the simulator's rules
(:func:`desim_uav.model.grid.apply_move`: a move off the grid hovers; a UAV
away does not move), and the devices they took; the later UAVs are still at
their cells of the slot's start. :func:`encode_shared` builds the slot's part
once, :func:`with_turn` adds a decision's blocks, :func:`moved_positions` the
earlier UAVs' post-move positions. The global view (``turn`` None, nothing
decided) is the state at the start of the slot.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from desim_uav.model.grid import apply_move


@dataclass(frozen=True)
class StateLayout:
    """Where each block of the table above sits in the state vector of D devices and U UAVs.

    The one place the layout is written down: the encoder, the per-device
    network, reward shaping and the trained policy all slice the vector
    through these fields (``x[layout.aoi]``, ...).
    """

    n_devices: int
    n_uavs: int
    aoi: slice = field(init=False)
    prob: slice = field(init=False)
    pos: slice = field(init=False)
    delta: slice = field(init=False)
    away: slice = field(init=False)
    turn: slice = field(init=False)
    taken: slice = field(init=False)
    size: int = field(init=False)

    def __post_init__(self) -> None:
        d, u = self.n_devices, self.n_uavs
        ends = {"aoi": d, "prob": d, "pos": 2 * u, "delta": u, "away": u, "turn": u, "taken": d}
        start = 0
        for name, width in ends.items():
            object.__setattr__(self, name, slice(start, start + width))
            start += width
        object.__setattr__(self, "size", start)

    @classmethod
    def from_sizes(cls, n_inputs: int, n_actions: int) -> StateLayout:
        """The layout of a network with ``n_inputs`` state entries and ``n_actions`` = 5 (D + 1) outputs."""
        d = n_actions // 5 - 1
        layout = cls(d, (n_inputs - 3 * d) // 5)
        if layout.size != n_inputs or n_actions != 5 * (d + 1):
            raise ValueError(f"no state layout has {n_inputs} inputs and {n_actions} actions")
        return layout


def n_actions(n_devices: int) -> int:
    return 5 * (n_devices + 1)


def decode(action: int) -> tuple[int, int]:
    """(device or -1, move) of a discrete action."""
    a = int(action)
    return a // 5 - 1, a % 5


def encode_action(device: int, move: int) -> int:
    return 5 * (int(device) + 1) + int(move)


def encode(obs, a_max: int, cells: int, battery_quanta: int, turn: int | None, taken, moves=()) -> np.ndarray:
    """The float32 state vector of the table above; ``turn`` None gives the global view.

    ``moves``: the moves UAVs 0..len(moves)-1 chose earlier in this slot (:func:`moved_positions`).
    """
    out = encode_shared(obs, a_max, cells, battery_quanta)
    pos = moved_positions(obs, moves, cells)
    return with_turn(out, StateLayout(len(obs.tolist("aoi")), len(obs.tolist("uav_cell"))), turn, taken, pos)


def moved_positions(obs, moves, cells: int) -> list[float]:
    """The position entries (x, y, / (cells - 1)) of UAVs 0..len(moves)-1 after their moves this slot.

    ``moves[k]`` is the move UAV k chose; it takes the UAV where the simulator will:
    :func:`~desim_uav.model.grid.apply_move` (a move off the grid hovers), and nowhere
    for a UAV that is away (its move is ignored). Same float64 division as :func:`encode_shared`.
    """
    if not len(moves):
        return []
    uav_cells, away = obs.tolist("uav_cell"), obs.tolist("away")
    span = max(cells - 1, 1)
    out: list[float] = []
    for k, mv in enumerate(moves):
        cell = tuple(uav_cells[k])
        if not away[k] and mv:
            cell, _ = apply_move(cell, int(mv), cells)
        out += (cell[0] / span, cell[1] / span)
    return out


def with_turn(shared: np.ndarray, layout: StateLayout, turn: int | None, taken, moved=()) -> np.ndarray:
    """A copy of the slot's shared state with the deciding-UAV and taken blocks filled in.

    ``moved`` (:func:`moved_positions`) overwrites the positions of the UAVs that already decided.
    """
    out = shared.copy()
    if len(moved):
        o = layout.pos.start
        out[o : o + len(moved)] = moved
    if turn is not None:
        out[layout.turn.start + turn] = 1.0
    o = layout.taken.start
    for dev in taken:
        out[o + dev] = 1.0
    return out


def local_view(x: np.ndarray, layout: StateLayout, turn: int) -> np.ndarray:
    """UAV ``turn``'s state under ``observation.view = "local"`` (in place, and returned): its own position,
    Delta and away flag, every device's AoI and predicted activity, and the other UAVs' positions; the other
    UAVs' Delta and away entries are 0 (docs/MODEL.md#agent-view)."""
    keep_delta, keep_away = x[layout.delta.start + turn], x[layout.away.start + turn]
    x[layout.delta] = 0.0
    x[layout.away] = 0.0
    x[layout.delta.start + turn], x[layout.away.start + turn] = keep_delta, keep_away
    return x


def nearest_uav(uav_cells, device_cells) -> np.ndarray:
    """(D,) int: each device's nearest UAV by the Manhattan distance between grid cells, ties to the lower
    index (docs/MODEL.md#claims); ``uav_cells`` (U, 2) and ``device_cells`` (D, 2), grid indices."""
    u, d = np.asarray(uav_cells), np.asarray(device_cells)
    dist = np.abs(d[None, :, 0] - u[:, None, 0]) + np.abs(d[None, :, 1] - u[:, None, 1])  # (U, D)
    return dist.argmin(0)  # the first of equal minima: the lower index


#: the predicted activity from which a device counts as likely active ("hot") in :func:`hand_off`
HOT = 0.5


def hand_off(owner: np.ndarray, dist: np.ndarray, prob) -> np.ndarray:
    """The claims' second step (docs/MODEL.md#claims): the likely-active devices (predicted activity >= :data:`HOT`)
    spread over the UAVs. UAV by UAV in index order, a UAV that owns none of them takes, from the UAVs that own two
    or more, the one nearest to it (ties: the lower device index). ``owner`` (D,): each device's UAV
    (:func:`nearest_uav`); ``dist`` (U, D): the UAVs' distances to the devices; ``prob`` (D,): the predicted
    activity every UAV sees. Returns the new owners (``owner`` is left as it is).

    On Python lists: a slot's handful of devices costs less that way than in array calls."""
    hot = [d for d, p in enumerate(prob.tolist() if isinstance(prob, np.ndarray) else prob) if p >= HOT]
    n_uavs = dist.shape[0]
    if len(hot) <= 1:  # nothing to spread
        return owner.copy()
    new = owner.tolist()
    count = [0] * n_uavs
    for d in hot:
        count[new[d]] += 1
    for u in range(n_uavs):
        if count[u]:
            continue
        spare = [d for d in hot if count[new[d]] >= 2]
        if not spare:
            break
        row = dist[u].tolist()
        d = min(spare, key=lambda k: (row[k], k))
        count[new[d]] -= 1
        new[d], count[u] = u, 1
    return np.array(new, dtype=owner.dtype)


class Claims:
    """The decentralised agents' convention (docs/MODEL.md#claims) on one world's grid of ``cells`` x ``cells``:
    each device belongs to one UAV, its nearest (:func:`nearest_uav`) unless :func:`hand_off` passes it to a UAV
    that has no likely-active device; every UAV leaves the others' devices to them. :meth:`leave` marks those in
    each UAV's ``taken`` block and masks their actions. Every input is what every UAV sees (the UAVs' cells, the
    predicted activity), so all compute the same owners. The distance from every cell to every device is a table
    made once."""

    def __init__(self, device_cells, cells: int) -> None:
        d = np.asarray(device_cells)
        g = np.arange(int(cells))
        self._cells = int(cells)
        self.device_cells = d.copy()
        self._seen: dict[tuple, tuple] = {}  # (UAV cells, likely-active devices) -> (others' devices, kept actions)
        self._dist = np.abs(np.repeat(g, cells)[:, None] - d[None, :, 0]) + np.abs(np.tile(g, cells)[:, None] - d[None, :, 1])
        self._by_team: dict[int, tuple] = {}  # U -> (U, U) float32 "not mine", (U, U, 5) int8 "mine", per action

    def serves(self, device_cells, cells: int) -> bool:
        """Whether these claims are the ones of ``device_cells`` on a grid of ``cells`` (so they can be kept)."""
        return int(cells) == self._cells and np.array_equal(np.asarray(device_cells), self.device_cells)

    def owners(self, uav_cells, prob) -> np.ndarray:
        """(D,) each device's UAV, for ``uav_cells`` (U (x, y) pairs) and the predicted activity ``prob`` (D,)."""
        return self._owners_at([x * self._cells + y for x, y in uav_cells], prob)

    def _owners_at(self, cell_indices, prob) -> np.ndarray:
        dist = self._dist.take(cell_indices, 0)
        return hand_off(dist.argmin(0), dist, prob)

    def leave(self, states: np.ndarray, masks: np.ndarray, layout: StateLayout, uav_cells) -> None:
        """In place on a slot's U states (U, n) and masks (U, 5 (D + 1)); ``uav_cells``: U (x, y) pairs. The
        predicted activity is the states' own (the same in every UAV's, in either view). The owners depend on
        the cells and on which devices are likely active alone, so each such case is worked out once."""
        prob = states[0, layout.prob].tolist()
        key = (tuple(x * self._cells + y for x, y in uav_cells), tuple(d for d, p in enumerate(prob) if p >= HOT))
        kept = self._seen.get(key)
        if kept is None:
            if len(self._seen) > 50_000:
                self._seen.clear()
            u = len(key[0])
            tables = self._by_team.get(u)
            if tables is None:
                eye = np.eye(u, dtype=np.int8)
                tables = self._by_team[u] = (1.0 - eye).astype(np.float32), np.repeat(eye[:, :, None], 5, 2)
            owner = self._owners_at(key[0], prob)
            not_mine, mine = tables  # taken by owner: [u, d] = device d is another's (not_mine), or u's, per move
            kept = self._seen[key] = not_mine.take(owner, 1), mine.take(owner, 1).reshape(u, -1).astype(masks.dtype, copy=False)
        others, keep = kept
        np.maximum(states[:, layout.taken], others, out=states[:, layout.taken])
        masks[:, 5:] *= keep


def cell_fraction(cell, cells: int) -> np.ndarray:
    """Grid indices as the state scales them: index / (cells - 1), in [0, 1] (array form)."""
    return np.asarray(cell, dtype=float) / max(cells - 1, 1)


def encode_shared(obs, a_max: int, cells: int, battery_quanta: int) -> np.ndarray:
    """The state without the per-decision blocks (deciding UAV, taken), computed once per slot.

    Built from the observation's Python lists in one ``np.array`` call (the
    numpy fields cost more to assemble than the arithmetic for D ~ 10); the
    values are the same float64 operations as the array form, then float32.
    """
    aoi = obs.tolist("aoi")
    uav_cells = obs.tolist("uav_cell")
    d, u = len(aoi), len(uav_cells)
    span = max(cells - 1, 1)  # cell_fraction, in list form
    vals = [a / a_max for a in aoi]
    vals += [0.0 if p < 0.0 else 1.0 if p > 1.0 else p for p in obs.tolist("prob")]
    for x, y in uav_cells:
        vals += (x / span, y / span)
    for dl in obs.tolist("delta"):
        r = dl / battery_quanta
        vals.append(0.0 if r < 0.0 else 1.0 if r > 1.0 else r)
    vals += [1.0 if a else 0.0 for a in obs.tolist("away")]
    vals += _ZEROS[: u + d] if u + d <= len(_ZEROS) else [0.0] * (u + d)
    return np.array(vals, dtype=np.float32)


_ZEROS = [0.0] * 256
_HOVER_ONLY = [True, False, False, False, False]
_MASKS: dict[tuple, np.ndarray] = {}


def action_mask(obs, turn: int, taken, n_devices: int) -> np.ndarray:
    """(5 (D + 1),) int8: 1 for the actions UAV ``turn`` may take now.

    Devices already taken this slot are masked; so are moves off the grid; a
    UAV that is away may only 'hover' (its move is ignored, its device sends
    straight to the BS).
    """
    moves = _HOVER_ONLY if obs.tolist("away")[turn] else obs.tolist("valid_moves")[turn]
    key = (*moves, n_devices)
    base = _MASKS.get(key)
    if base is None:  # one array per pattern of valid moves and D, copied for each decision
        base = _MASKS[key] = np.array(moves * (n_devices + 1), dtype=np.int8)
    out = base.copy()
    for dev in taken:
        out[5 * (dev + 1) : 5 * (dev + 2)] = 0
    return out


_TEAM_MASKS: dict[tuple, np.ndarray] = {}


def team_masks(obs, n_devices: int) -> np.ndarray:
    """(U, 5 (D + 1)) int8: :func:`action_mask` of every UAV with nothing taken yet (the decentralised agents,
    who all decide at the slot's start), one array per pattern of away flags and valid moves, copied."""
    key = (n_devices, tuple(obs.tolist("away")), tuple(map(tuple, obs.tolist("valid_moves"))))
    base = _TEAM_MASKS.get(key)
    if base is None:
        if len(_TEAM_MASKS) > 10_000:
            _TEAM_MASKS.clear()
        base = _TEAM_MASKS[key] = np.stack([action_mask(obs, u, (), n_devices) for u in range(len(key[1]))])
    return base.copy()
