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
R(t) (``desim_uav.model.reward.regret_shares``, docs/MODEL.md L23):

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
    broadcast_to: Any


TORCH = _Ops(torch.cat, torch.stack, torch.minimum, lambda x, c: x.clamp(max=c), torch.relu, torch.matmul,
             torch.broadcast_to)
NUMPY = _Ops(np.concatenate, np.stack, np.minimum, np.minimum, lambda x: np.maximum(x, 0.0), np.matmul,
             np.broadcast_to)


@dataclass(frozen=True)
class _Kit:
    """One array library's view of a network: its operations, its layers as functions, its constants."""

    ops: _Ops
    ctx: Any
    enc: Any  # () -> (W_var (8, h), W_delta_away (2, h), W_cells (2, h), bias (h,))
    head: Any
    move_coef: Any
    device_cells: Any  # (D, 2)
    move_steps: Any  # (5, 2), or None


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
        self._torch_kit = _Kit(TORCH, self.ctx, self._torch_enc, self.head, getattr(self, "move_coef", None),
                               None, None)

    def spec(self) -> dict[str, Any]:
        """What rebuilds this network (its constants come back with its state dict):
        :func:`policies.dqn.network.network_from_spec`."""
        return {"kind": "device", "n_devices": self.n_devices, "n_uavs": self.n_uavs, "width": self.width,
                "move_features": self.move_features, "grid_cells": self.grid_cells, "decomposed": self.decomposed}

    # -- the forward pass, written once for both array libraries (k: a _Kit) -------------------------
    def _torch_enc(self) -> tuple:
        w = self.enc.weight.T
        return w[:8], w[8:10], w[10:12], self.enc.bias

    def _kit(self) -> _Kit:
        k = self._torch_kit  # the buffers are read at each call: load_state_dict may have replaced them
        return _Kit(k.ops, k.ctx, k.enc, k.head, k.move_coef, self.device_cells,
                    self.move_steps if self.move_features else None)

    def _per_uav(self, s, k: _Kit) -> tuple:
        """The deciding-UAV one-hot (B, U); every UAV's x, y, Delta, away (B, U, 4); the deciding UAV's
        four (B, 4), picked by one product with the one-hot (exact: one term, or none in the global view)."""
        lay, b, u = self.layout, s.shape[0], self.n_uavs
        turn = s[:, lay.turn]
        per = k.ops.cat([s[:, lay.pos].reshape(b, u, 2), s[:, lay.delta, None], s[:, lay.away, None]], 2)
        return turn, per, k.ops.matmul(turn[:, None, :], per)[:, 0]

    def _features(self, s, k: _Kit, per_uav: tuple):
        """The first 8 columns of phi_d(s) in the module docstring, (B, D, 8): those that differ between
        devices and states. The other 4 (the deciding UAV's Delta and away flag, the device's own cell)
        enter the encoder as one term per state and one per device (:meth:`_rows`), not as columns.

        Written per coordinate, as sums of two terms rather than reductions over a last axis of 2:
        the same float32 operations, without torch's slow kernels for tiny trailing axes.
        """
        u, lay, ops = self.n_uavs, self.layout, k.ops
        turn, per, me = per_uav
        aoi, prob = s[:, lay.aoi], s[:, lay.prob]
        dx, dy = k.device_cells[:, 0], k.device_cells[:, 1]
        rx, ry = dx[None] - me[:, 0:1], dy[None] - me[:, 1:2]
        far = abs(dx - per[..., 0:1]) + abs(dy - per[..., 1:2]) + turn[:, :, None] * _OTHER_FAR  # (B, U, D)
        other = far[:, 0]
        for v in range(1, u):
            other = ops.minimum(other, far[:, v])
        cols = [aoi, prob, s[:, lay.taken], aoi * prob, rx, ry, abs(rx) + abs(ry), ops.clamp_max(other, _OTHER_CAP)]
        return ops.stack(cols, -1)

    def _move_distances(self, k: _Kit, per_uav: tuple):
        """(B, 2, D, 5): L1_dm, then L2_dm, of the module docstring (``move_features`` only)."""
        me = per_uav[2]
        after = me[:, None, 0:2] + k.move_steps[None]  # (B, 5, 2)
        ox = k.device_cells[None, :, 0, None] - after[:, None, :, 0]  # (B, D, 5)
        oy = k.device_cells[None, :, 1, None] - after[:, None, :, 1]
        return k.ops.stack([abs(ox) + abs(oy), ox * ox + oy * oy], 1)

    def _inputs(self, s, k: _Kit) -> tuple:
        """(phi's 8 varying columns, the deciding UAV's (Delta, away) (B, 2), the post-move distances or None)."""
        per_uav = self._per_uav(s, k)
        moves = self._move_distances(k, per_uav) if self.move_features else None
        return self._features(s, k, per_uav), per_uav[2][:, 2:4], moves

    def _rows(self, s, k: _Kit, inputs: tuple | None = None):
        ops, (b, d) = k.ops, (s.shape[0], self.n_devices)
        phi, delta_away, moves = self._inputs(s, k) if inputs is None else inputs
        w_var, w_delta_away, w_cells, bias = k.enc()  # enc's weight by its columns: 8, 2, 2
        # enc(phi_d) + ctx(s) = phi_var W_var + cell_d W_cells + (the state's part: Delta, away, bias, ctx)
        state = k.ctx(s) + ops.matmul(delta_away, w_delta_away) + bias  # (B, h): also 'nobody's row, phi_0 = 0
        h = state.shape[1]
        dev = ops.matmul(phi.reshape(b * d, 8), w_var).reshape(b, d, h) + ops.matmul(k.device_cells, w_cells)
        e = ops.relu(ops.cat([state[:, None, :], dev + state[:, None, :]], 1))  # (B, D + 1, h), row 0 'nobody'
        n = d + 1
        q = k.head(e.reshape(b * n, h)).reshape(b, n, -1)
        if self.move_features:  # on the device rows' serve values only: 'nobody' serves no one
            kk = k.move_coef(e[:, 1:].reshape(b * d, h)).reshape(b, d, 2)
            move = kk[..., 0:1] * moves[:, 0] + kk[..., 1:2] * moves[:, 1]  # (B, D, 5)
            q = ops.cat([q[:, :1], ops.cat([q[:, 1:, :5] + move, q[:, 1:, 5:]], 2)], 1)
        return q

    def _values(self, q, k: _Kit):
        """Q(s, .) (B, 5 (D + 1)) from the rows: decomposed, Q(s, (d', m)) = sum_d skip_d(m) + glob_d'(m),
        plus serve_d'(m) - skip_d'(m) when d' is a device."""
        b = q.shape[0]
        if self.decomposed:
            serve, skip, glob = q[..., :5], q[..., 5:10], q[..., 10:]
            total = glob + skip[:, 1:].sum(1)[:, None]
            q = k.ops.cat([total[:, :1], total[:, 1:] + serve[:, 1:] - skip[:, 1:]], 1)
        return q.reshape(b, 5 * (self.n_devices + 1))

    # -- the torch module -----------------------------------------------------------------------------
    def features(self, s: torch.Tensor) -> torch.Tensor:
        """phi_d(s) of the module docstring, all 12 columns, (B, D, N_FEATURES) (the forward pass feeds the
        last 4 to the encoder without materialising them: :meth:`_rows`)."""
        k = self._kit()
        per_uav = self._per_uav(s, k)
        b, d = s.shape[0], self.n_devices
        rest = torch.cat([per_uav[2][:, None, 2:4].expand(b, d, 2), self.device_cells[None].expand(b, d, 2)], 2)
        return torch.cat([self._features(s, k, per_uav), rest], 2)

    def move_distances(self, s: torch.Tensor) -> torch.Tensor:
        """(B, 2, D, 5): L1_dm, then L2_dm, of the module docstring (``move_features`` only)."""
        k = self._kit()
        return self._move_distances(k, self._per_uav(s, k))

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
        return self._values(q, self._torch_kit)

    def total(self, q: torch.Tensor) -> torch.Tensor:
        """Q(s, .) (B, 5 (D + 1)) from the rows of a decomposed network (:meth:`_values`)."""
        return self._values(q, self._torch_kit)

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
    def numpy_forward(self):
        """A function X -> Q(X, .) for float32 states, (B, n_in) -> (B, 5 (D + 1)) (one state (n_in,) ->
        (5 (D + 1),)): the forward pass above on numpy views of this module's layers and buffers, so it
        follows the optimiser's in-place updates (build it after ``load_state_dict``, as training and
        ``DqnPolicy`` do)."""
        w = self.enc.weight.detach().numpy().T
        pieces = (w[:8], w[8:10], w[10:12], self.enc.bias.detach().numpy())
        k = _Kit(NUMPY, numpy_layer(self.ctx), lambda: pieces, numpy_layer(self.head),
                 numpy_layer(self.move_coef) if self.move_features else None, self.device_cells.numpy(),
                 self.move_steps.numpy() if self.move_features else None)

        def forward(x: np.ndarray) -> np.ndarray:
            if x.ndim == 1:
                return forward(x[None])[0]
            return self._values(self._rows(x, k), k)

        return forward
