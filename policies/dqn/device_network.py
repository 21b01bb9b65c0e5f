"""A per-device Q-network (``network.kind = "device"``; not in the paper).

Table I's MLP maps the whole state to 5 (D + 1) values, so it must learn
"serve the oldest active device nearby" once for every device index. This
network scores every device with one shared scorer instead, from that
device's own features and a summary of the whole state:

    c        = ctx(s)                                  (MLP on the state vector of envs/features.py)
    e_d      = ReLU(enc(phi_d(s)) + c)                 (one row per device)
    Q(s, (d, m)) = head(e_d)[m]                        (m: the 5 moves)
    Q(s, (nobody, m)) = head(e_0)[m],  e_0 = ReLU(enc(phi_0(s)) + c)

"Nobody" is scored by the same head as a virtual device phi_0 whose features are
all 0 (no age, no activity, no cell) except the deciding UAV's Delta and away
flag. A separate head for it would be trained only by the 5 of the 5 (D + 1)
actions that pick nobody, drift, and be picked where it overestimates; through
the shared head its value is "a device worth nothing" from the start.

With ``move_features`` (``network.move_features``) the device rows also get a
term linear in two features of the (device, move) pair, with weights that the
device's embedding sets (decomposed: on the serve values, the part a service's power enters):

    Q(s, (d, m)) += k(e_d) . [L1_dm, L2_dm]

where L1_dm and L2_dm are the Manhattan and the squared Euclidean distance from
the device's cell to the UAV's cell *after* move m, / (cells - 1) and
/ (cells - 1)^2. A served device's power grows with the squared horizontal
distance from the UAV's post-move cell (Sec. II-C.3: P_d ~ L_du^2 + h^2), so
this puts the move-dependent part of the immediate cost within one linear
layer instead of asking the head to learn |dx - m_x| from dx.

With ``decomposed`` (``network.decompose``, reward decomposition) the head
gives 15 values per row instead of 5, and Q is a sum of D + 1 parts, one per
term of r(t): device d's term -(A_d + zeta1 P_d)/D less the weighted share of R(t) that
its own resource carries when it was scheduled silent, then the idle resources' share of
R(t) (``desim_uav.model.reward.regret_shares``, docs/MODEL.md#reward-decomposition):

    Q_d(s, (d', m)) = serve_d(m) if d' = d, else skip_d(m)      (device d's part)
    Q_R(s, (d', m)) = glob_d'(m)                                 (the idle part; d' may be nobody)
    Q(s, a) = sum_d Q_d(s, a) + Q_R(s, a)

where serve, skip and glob are the three 5-vectors of a row. Each part is
trained on its own term (:func:`policies.dqn.update.td_loss_decomposed`), so a
device's value is learned from that device's own age and power instead of
from the sum over all devices (van Seijen et al. 2017, Hybrid Reward
Architecture). :meth:`DeviceQNetwork.parts` gives the parts of chosen actions.

It reads the same state vector and gives the same 5 (D + 1) outputs in the
same order (``a = 5 (d + 1) + m``) as :class:`policies.dqn.network.QNetwork`,
so replay, masking, targets, checkpoints and :class:`~policies.dqn.agent.DqnPolicy`
are shared. The device features phi_d (all from the state, plus the devices'
grid cells, constants of a fixed-layout world held as a buffer):

=====================  ==============================================
A_d / A_max, p̂_d       the device's AoI and predicted activity
taken_d                already scheduled this slot by an earlier UAV
A_d p̂_d                their product (the expected age a service removes)
dx, dy, |dx| + |dy|    device cell minus the deciding UAV's, / (cells - 1)
other                  Manhattan distance to the nearest *other* UAV (capped at 2); the UAVs
                       that decided earlier in the slot are at their post-move cells in the state
Delta, away            the deciding UAV's energy margin and away flag
x_d, y_d               the device's own cell, / (cells - 1)
=====================  ==============================================

:meth:`DeviceQNetwork.numpy_forward` is the acting path: the same code as the torch
module, run on numpy arrays that view the module's own layers
(:func:`policies.dqn.layers.numpy_layer`), for a batch of states; equal to the torch
module within float32 (tested). The forward is written once, over a small
table of array operations (:data:`TORCH`, :data:`NUMPY`), so a change to the
network cannot leave a stale copy behind.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from desim_uav.envs.features import StateLayout
from desim_uav.model.grid import MOVES
from policies.dqn.layers import numpy_layer

N_FEATURES = 12
_OTHER_FAR = 4.0  # added to the deciding UAV's own distance so that the min skips it
_OTHER_CAP = 2.0


@dataclass(frozen=True)
class _Ops:
    """The array operations the forward pass uses, for one array library (torch or numpy)."""

    cat: Any
    stack: Any
    minimum: Any
    clamp_max: Any
    relu: Any
    matmul: Any
    mm: Any  #: the product of two 2-D arrays (numpy: np.dot, without matmul's ufunc dispatch)


TORCH = _Ops(torch.cat, torch.stack, torch.minimum, lambda x, c: x.clamp(max=c), torch.relu, torch.matmul, torch.mm)
def _np_stack(arrays: list, axis: int) -> np.ndarray:
    """``np.stack`` for the two axes used here, without its per-call checks (a few µs at this size)."""
    if axis == -1:
        return np.concatenate([a[..., None] for a in arrays], -1)
    return np.concatenate([a[:, None] for a in arrays], 1)  # axis 1


NUMPY = _Ops(np.concatenate, _np_stack, np.minimum, np.minimum, lambda x: np.maximum(x, 0.0), np.matmul, np.dot)


@dataclass(frozen=True)
class _Kit:
    """One array library's view of a network: its operations, its layers as functions, its constants."""

    ops: _Ops
    ctx: Any
    enc: Any
    head: Any
    move_coef: Any
    device_cells: Any  # (D, 2)
    move_steps: Any  # (5, 2), or None
    zeros8: Any  # b -> zeros (b, 1, 8): 'nobody's first 8 features
    zeros2: Any  # n -> zeros (1, n, 2), to broadcast (B, 1, 2) over n rows
    cells0: Any  # b -> (b, D + 1, 2): every row's own cell, 'nobody's 0


class DeviceQNetwork(nn.Module):
    def __init__(self, n_devices: int, n_uavs: int, width: int = 64, device_cells: np.ndarray | None = None,
                 move_features: bool = False, grid_cells: int = 11, decomposed: bool = False):
        super().__init__()
        self.decomposed = bool(decomposed)
        self.n_devices, self.n_uavs = int(n_devices), int(n_uavs)
        self.width, self.grid_cells = int(width), int(grid_cells)
        self.layout = StateLayout(self.n_devices, self.n_uavs)
        cells = np.zeros((n_devices, 2)) if device_cells is None else np.asarray(device_cells, dtype=float)
        self.register_buffer("device_cells", torch.as_tensor(cells, dtype=torch.float32).reshape(n_devices, 2))
        self.move_features = bool(move_features)
        if self.move_features:  # the 5 moves in the state's units (a buffer: a loaded run brings its grid's)
            steps = MOVES / max(int(grid_cells) - 1, 1)
            self.register_buffer("move_steps", torch.as_tensor(steps, dtype=torch.float32))
        h = int(width)
        self.ctx = nn.Sequential(nn.Linear(self.layout.size, h), nn.ReLU(), nn.Linear(h, h))
        self.enc = nn.Linear(N_FEATURES, h)
        self.head = nn.Sequential(nn.Linear(h, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU(),
                                  nn.Linear(h, 15 if self.decomposed else 5))
        if self.move_features:
            self.move_coef = nn.Linear(h, 2)

    def spec(self) -> dict[str, Any]:
        """What rebuilds this network (its constants come back with its state dict):
        :func:`policies.dqn.network.network_from_spec`."""
        return {"kind": "device", "n_devices": self.n_devices, "n_uavs": self.n_uavs, "width": self.width,
                "move_features": self.move_features, "grid_cells": self.grid_cells, "decomposed": self.decomposed}

    # -- the forward pass, written once for both array libraries (k: a _Kit) -------------------------
    def _kit(self) -> _Kit:
        """The torch kit; the buffers are read at each call (load_state_dict may have replaced them)."""
        cells = self.device_cells
        return _Kit(TORCH, self.ctx, self.enc, self.head, getattr(self, "move_coef", None), cells,
                    self.move_steps if self.move_features else None,
                    lambda b: cells.new_zeros(b, 1, 8), lambda n: cells.new_zeros(1, n, 2),
                    lambda b: torch.cat([cells.new_zeros(1, 2), cells])[None].expand(b, -1, -1))

    def _geometry(self, s, k: _Kit) -> tuple:
        """What depends on the UAVs' cells and the turn only: the device offsets from the deciding UAV rx, ry
        and their Manhattan lengths (B, D), the capped distance to the nearest other UAV (B, D), and with
        ``move_features`` the post-move distances (B, 2, D, 5), L1_dm then L2_dm of the module docstring.

        Written per coordinate, as sums of two terms rather than reductions over a last axis of 2:
        the same float32 operations, without torch's slow kernels for tiny trailing axes. The deciding UAV's
        cell is picked by one product with the turn's one-hot (exact: one term, or none in the global view).
        """
        lay, ops, b, u = self.layout, k.ops, s.shape[0], self.n_uavs
        turn, pos = s[:, lay.turn], s[:, lay.pos].reshape(b, u, 2)
        me = ops.matmul(turn[:, None, :], pos)[:, 0]  # (B, 2)
        dx, dy = k.device_cells[:, 0], k.device_cells[:, 1]
        rx, ry = dx[None] - me[:, 0:1], dy[None] - me[:, 1:2]
        far = abs(dx - pos[..., 0:1]) + abs(dy - pos[..., 1:2]) + turn[:, :, None] * _OTHER_FAR  # (B, U, D)
        other = far[:, 0]
        for v in range(1, u):
            other = ops.minimum(other, far[:, v])
        moves = None
        if self.move_features:
            after = me[:, None, :] + k.move_steps[None]  # (B, 5, 2)
            ox = k.device_cells[None, :, 0, None] - after[:, None, :, 0]  # (B, D, 5)
            oy = k.device_cells[None, :, 1, None] - after[:, None, :, 1]
            moves = ops.stack([abs(ox) + abs(oy), ox * ox + oy * oy], 1)
        return rx, ry, abs(rx) + abs(ry), ops.clamp_max(other, _OTHER_CAP), moves

    def _inputs(self, s, k: _Kit, geometry: tuple | None = None) -> tuple:
        """(the first 8 columns of phi_d(s), (B, D, 8); the deciding UAV's (Delta, away), (B, 2); the post-move
        distances or None). The other 4 columns of phi_d (Delta, away, the device's own cell) enter the encoder
        as one term per state and one per device (:meth:`_rows`), not as columns. ``geometry``:
        :meth:`_geometry` of ``s``, if known."""
        lay, ops = self.layout, k.ops
        turn = s[:, lay.turn]
        delta_away = ops.matmul(turn[:, None, :], ops.stack([s[:, lay.delta], s[:, lay.away]], -1))[:, 0]
        rx, ry, l1, other, moves = self._geometry(s, k) if geometry is None else geometry
        aoi, prob = s[:, lay.aoi], s[:, lay.prob]
        phi = ops.stack([aoi, prob, s[:, lay.taken], aoi * prob, rx, ry, l1, other], -1)
        return phi, delta_away, moves

    def _rows(self, s, k: _Kit, inputs: tuple | None = None):
        ops, (b, d) = k.ops, (s.shape[0], self.n_devices)
        phi, delta_away, moves = self._inputs(s, k) if inputs is None else inputs
        n = d + 1
        # phi_d of every row, 'nobody' (row 0) first: its features all 0 but the deciding UAV's Delta and away flag
        x = ops.cat([ops.cat([k.zeros8(b), phi], 1), delta_away[:, None, :] + k.zeros2(n), k.cells0(b)], 2)
        e = ops.relu(k.enc(x.reshape(b * n, N_FEATURES)).reshape(b, n, -1) + k.ctx(s)[:, None, :])  # (B, D + 1, h)
        h = e.shape[2]
        n = d + 1
        q = k.head(e.reshape(b * n, h)).reshape(b, n, -1)
        if self.move_features:  # on the device rows' serve values only: 'nobody' serves no one
            kk = k.move_coef(e[:, 1:].reshape(b * d, h)).reshape(b, d, 2)
            q[:, 1:, :5] += kk[..., 0:1] * moves[:, 0] + kk[..., 1:2] * moves[:, 1]  # (B, D, 5), in place
        return q

    def _values(self, q, k: _Kit):
        """Q(s, .) (B, 5 (D + 1)) from the rows: decomposed, Q(s, (d', m)) = sum_d skip_d(m) + glob_d'(m),
        plus serve_d'(m) - skip_d'(m) when d' is a device."""
        b = q.shape[0]
        if self.decomposed:
            skip = q[:, 1:, 5:10]
            total = q[..., 10:] + skip.sum(1)[:, None]
            total[:, 1:] += q[:, 1:, :5] - skip  # in place on a fresh array: one operation fewer than a join
            q = total
        return q.reshape(b, 5 * (self.n_devices + 1))

    # -- the torch module -----------------------------------------------------------------------------
    def features(self, s: torch.Tensor) -> torch.Tensor:
        """phi_d(s) of the module docstring, all 12 columns, (B, D, N_FEATURES) (the forward pass feeds the
        last 4 to the encoder without materialising them: :meth:`_rows`)."""
        phi, delta_away, _ = self._inputs(s, self._kit())
        b, d = s.shape[0], self.n_devices
        rest = torch.cat([delta_away[:, None].expand(b, d, 2), self.device_cells[None].expand(b, d, 2)], 2)
        return torch.cat([phi, rest], 2)

    def move_distances(self, s: torch.Tensor) -> torch.Tensor:
        """(B, 2, D, 5): L1_dm, then L2_dm, of the module docstring (``move_features`` only)."""
        return self._geometry(s, self._kit())[4]

    def inputs(self, s: torch.Tensor) -> tuple:
        """What :meth:`rows` derives from ``s`` without parameters (:meth:`_inputs`): the device features,
        the deciding UAV's Delta and away flag, and with ``move_features`` the post-move distances. A batch of states and next states can share one call (update.py)."""
        return self._inputs(s, self._kit())

    def same_inputs(self, other: DeviceQNetwork) -> bool:
        """Whether :meth:`inputs` of ``other`` equal this network's for every state (same buffers)."""
        return (self.move_features == other.move_features and torch.equal(self.device_cells, other.device_cells)
                and (not self.move_features or torch.equal(self.move_steps, other.move_steps)))

    def rows(self, s: torch.Tensor, inputs: tuple | None = None) -> torch.Tensor:
        """The head's outputs for every row (B, D + 1, 5), row 0 'nobody'; decomposed: (B, D + 1, 15),
        [serve | skip | glob]. The move term (``move_features``) is already on the device rows' serve values.
        ``inputs``: :meth:`inputs` of ``s``, if already computed."""
        return self._rows(s, self._kit(), inputs)

    def forward(self, s: torch.Tensor) -> torch.Tensor:
        if s.dim() == 1:  # one state, as QNetwork accepts
            return self.forward(s[None])[0]
        return self.values(self.rows(s))

    def values(self, q: torch.Tensor) -> torch.Tensor:
        """Q(s, .) (B, 5 (D + 1)) from :meth:`rows`."""
        return self._values(q, self._kit())

    def total(self, q: torch.Tensor) -> torch.Tensor:
        """Q(s, .) (B, 5 (D + 1)) from the rows of a decomposed network (:meth:`_values`)."""
        return self._values(q, self._kit())

    def parts(self, s: torch.Tensor, a: torch.Tensor, q: torch.Tensor | None = None) -> torch.Tensor:
        """(B, D + 1): the parts Q_d(s, a), then Q_R(s, a), of actions ``a`` (``decomposed`` only);
        ``q``: the rows of ``s`` if already computed."""
        q = self.rows(s) if q is None else q
        b, d = s.shape[0], self.n_devices
        row, m = a // 5, a % 5
        pick = m[:, None, None].expand(b, d, 1)
        serve = q[:, 1:, :5].gather(2, pick)[..., 0]  # (B, D): serve_d(m)
        skip = q[:, 1:, 5:10].gather(2, pick)[..., 0]
        served = (row - 1)[:, None] == torch.arange(d)[None]  # the device a serves (none for 'nobody')
        glob = q[torch.arange(b), row, 10 + m]
        return torch.cat([torch.where(served, serve, skip), glob[:, None]], 1)

    # -- the acting path --------------------------------------------------------------------------------
    def _placement_tables(self, k: _Kit, dtype):
        """A function X -> :meth:`_geometry` of X, or None, for a team's slot: X (U, n) the U UAVs' states at one
        placement, UAV u's turn in row u, every UAV on a grid cell (U > 1; else None). Read from per-cell tables:
        what depends on the deciding UAV's cell alone (its offsets and post-move distances) and each cell's
        distance to every device, computed once by :meth:`_geometry` itself and by its own expression, so the
        values are the same to the last bit (tested). A placement's whole geometry rarely repeats (a trained team
        meets a new one in most slots); its cells always do."""
        u, g = self.n_uavs, self.grid_cells
        if u < 2:
            return lambda x: None
        lay, span = self.layout, max(g - 1, 1)
        grid = np.stack(np.meshgrid(np.arange(g), np.arange(g), indexing="ij"), -1).reshape(-1, 2)
        at_cell = (grid / span).astype(np.float32).astype(dtype)  # (C, 2): a UAV's entries there, as a state holds them
        probe = np.zeros((len(grid), lay.size), dtype)  # UAV 0 on each cell, deciding
        probe[:, lay.pos.start : lay.pos.start + 2] = at_cell
        probe[:, lay.turn.start] = 1.0
        rx, ry, l1, _, moves = self._geometry(probe, k)
        far = l1  # (C, D): each cell's distance to every device, _geometry's far before the turn's term
        turns = np.eye(u, dtype=dtype)
        own = turns[:, :, None] * np.asarray(_OTHER_FAR, dtype)  # the deciding UAV's own term

        def geometry(x: np.ndarray) -> tuple | None:
            if x.shape[0] != u:
                return None
            pos = x[:, lay.pos]
            if not (np.array_equal(x[:, lay.turn], turns) and (pos == pos[0]).all()):
                return None
            cid = np.rint(pos[0] * span).astype(np.intp).reshape(u, 2) @ np.array([g, 1])
            if not np.array_equal(at_cell.take(cid, 0, mode="clip").reshape(-1), pos[0]):
                return None  # off the grid: a hand-made state
            other = (far.take(cid, 0)[None] + own).min(1)  # (U, D): for UAV u, the nearest UAV but itself
            return (rx.take(cid, 0), ry.take(cid, 0), l1.take(cid, 0), np.minimum(other, _OTHER_CAP),
                    None if moves is None else moves.take(cid, 0))

        return geometry

    def numpy_forward(self, fixed: bool = False):
        """A function X -> Q(X, .) for float32 states, (B, n_in) -> (B, 5 (D + 1)) (one state (n_in,) ->
        (5 (D + 1),)): the forward pass above in numpy. By default on float32 *views* of this module's layers
        and buffers, so it follows the optimiser's in-place updates (training's acting path; build it after
        ``load_state_dict``). ``fixed=True`` (a policy whose weights no longer change, ``DqnPolicy``): on
        float64 copies of them, so a state's Q-values are the same to 1e-15 whatever the batch it comes in,
        and a replication decides as one run or side by side with others (:mod:`desim_uav.lockstep`); in
        float32 the matrix products' rounding depends on the batch's size and a near-tied argmax can flip.
        For one to four states at a time it keeps the parameter-free geometry of each UAV placement and turn
        (:meth:`_geometry`: the device cells are constants), of each state and of each such batch (a team's
        slot), the same values it would compute; a team's slot that meets a new placement, or a team of more than
        four UAVs, reads it from per-cell tables (:meth:`_placement_tables`), the same to the last bit. The memo
        and the tables hold the device cells of the moment it is built."""
        dtype = np.float64 if fixed else np.float32
        cells = self.device_cells.numpy().astype(dtype) if fixed else self.device_cells.numpy()
        cells0 = np.concatenate([np.zeros((1, 2), dtype), cells])[None]  # (1, D + 1, 2)
        zeros2 = np.zeros((1, self.n_devices + 1, 2), dtype)
        by_b: dict[int, tuple] = {}  # the constants at batch size b (a handful of sizes per run)

        def consts(b: int) -> tuple:
            if b not in by_b:
                by_b[b] = (np.zeros((b, 1, 8), dtype), np.ascontiguousarray(np.broadcast_to(cells0, (b, *cells0.shape[1:]))))
            return by_b[b]

        steps = self.move_steps.numpy().astype(dtype) if self.move_features else None
        k = _Kit(NUMPY, numpy_layer(self.ctx, dtype), numpy_layer(self.enc, dtype), numpy_layer(self.head, dtype),
                 numpy_layer(self.move_coef, dtype) if self.move_features else None, cells, steps,
                 lambda b: consts(b)[0], lambda n: zeros2, lambda b: consts(b)[1])

        lay = self.layout
        keys = np.r_[np.arange(lay.pos.start, lay.pos.stop), np.arange(lay.turn.start, lay.turn.stop)]
        team_geometry = self._placement_tables(k, dtype)
        at: dict[bytes, tuple] = {}  # geometry by one state's UAV cells and turn, or by a small batch's
        rows_of: dict[bytes, tuple] = {}  # a state's (batch geometry, row), cut out when first asked for alone

        def row_geometry(key: bytes) -> tuple | None:
            hit = at.get(key)
            if hit is None and key in rows_of:
                batch, i = rows_of.pop(key)
                hit = at[key] = tuple(None if g is None else g[i : i + 1] for g in batch)
            return hit

        def keep(key: bytes, geometry: tuple) -> None:
            if len(at) + len(rows_of) > 50_000:
                at.clear()
                rows_of.clear()
            at[key] = geometry

        def geometry_of(row: np.ndarray) -> tuple:
            key = row[keys].tobytes()
            hit = row_geometry(key)
            if hit is None:
                hit = self._geometry(row[None], k)
                keep(key, hit)
            return hit

        def forward(x: np.ndarray) -> np.ndarray:
            if x.ndim == 1:
                return forward(x[None])[0]
            x = x.astype(dtype, copy=False)
            if x.shape[0] == 1:  # acting one state at a time: its geometry repeats, keep it
                geometry = geometry_of(x[0])
            elif x.shape[0] <= 4:  # a few states (a team's UAVs, runs side by side): the batch's, else its rows'
                whole = x[:, keys].tobytes()
                geometry = at.get(whole)
                if geometry is None:
                    geometry = team_geometry(x)  # a team's slot: from the per-cell tables
                    if geometry is None:
                        row_keys = [r[keys].tobytes() for r in x]
                        rows = [row_geometry(key) for key in row_keys]
                        if any(g is None for g in rows):  # one pass for the batch: the same values row by row
                            geometry = self._geometry(x, k)
                            for i, key in enumerate(row_keys):
                                if rows[i] is None:
                                    rows_of[key] = geometry, i
                        else:
                            geometry = tuple(None if g[0] is None else np.concatenate(g) for g in zip(*rows, strict=True))
                    keep(whole, geometry)
            else:
                geometry = team_geometry(x)  # a team of more than 4 UAVs: its tables; else computed
            return self._values(self._rows(x, k, self._inputs(x, k, geometry)), k)

        return forward
