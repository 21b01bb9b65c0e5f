"""A per-device Q-network (``DqnConfig.network = "device"``; not in the paper).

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

With ``move_features`` (``DqnConfig.move_features``) the device rows also get a
term linear in two features of the (device, move) pair, with weights that the
device's embedding sets (decomposed: on the serve values, the part a service's power enters):

    Q(s, (d, m)) += k(e_d) . [L1_dm, L2_dm]

where L1_dm and L2_dm are the Manhattan and the squared Euclidean distance from
the device's cell to the UAV's cell *after* move m, / (cells - 1) and
/ (cells - 1)^2. A served device's power grows with the squared horizontal
distance from the UAV's post-move cell (Sec. II-C.3: P_d ~ L_du^2 + h^2), so
this puts the move-dependent part of the immediate cost within one linear
layer instead of asking the head to learn |dx - m_x| from dx.

With ``decomposed`` (``DqnConfig.decompose``, reward decomposition) the head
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

:meth:`DeviceQNetwork.numpy_forward` is the same forward pass in numpy for one state
(the acting path), equal to the torch module within float32 (tested).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from desim_uav.envs.features import StateLayout
from desim_uav.model.grid import MOVES
from policies.dqn.layers import linear_views

N_FEATURES = 12
_OTHER_FAR = 4.0  # added to the deciding UAV's own distance so that the min skips it
_OTHER_CAP = 2.0


class DeviceQNetwork(nn.Module):
    def __init__(self, n_devices: int, n_uavs: int, width: int = 64, device_cells: np.ndarray | None = None,
                 move_features: bool = False, grid_cells: int = 11, decomposed: bool = False):
        super().__init__()
        self.decomposed = bool(decomposed)
        self.n_devices, self.n_uavs = int(n_devices), int(n_uavs)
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

    def _per_uav(self, s: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The deciding-UAV one-hot (B, U); every UAV's x, y, Delta, away (B, U, 4); the deciding UAV's
        four (B, 4), picked by one product with the one-hot (exact: one term, or none in the global view)."""
        lay, b, u = self.layout, s.shape[0], self.n_uavs
        turn = s[:, lay.turn]
        per = torch.cat([s[:, lay.pos].reshape(b, u, 2), s[:, lay.delta, None], s[:, lay.away, None]], 2)
        return turn, per, torch.bmm(turn[:, None, :], per)[:, 0]

    def features(self, s: torch.Tensor, per_uav: tuple | None = None) -> torch.Tensor:
        """phi_d(s) of the module docstring, (B, D, N_FEATURES); ``per_uav``: :meth:`_per_uav` of ``s``.

        Written per coordinate, as sums of two terms rather than reductions over a last axis of 2:
        the same float32 operations, without torch's slow kernels for tiny trailing axes.
        """
        d, u, lay = self.n_devices, self.n_uavs, self.layout
        b = s.shape[0]
        turn, per, me = self._per_uav(s) if per_uav is None else per_uav
        aoi, prob, taken = s[:, lay.aoi], s[:, lay.prob], s[:, lay.taken]
        dx, dy = self.device_cells[:, 0], self.device_cells[:, 1]
        rx, ry = dx[None] - me[:, 0:1], dy[None] - me[:, 1:2]
        far = (dx - per[..., 0:1]).abs() + (dy - per[..., 1:2]).abs() + turn[:, :, None] * _OTHER_FAR  # (B, U, D)
        other = far[:, 0]
        for v in range(1, u):
            other = torch.minimum(other, far[:, v])
        cols = [aoi, prob, taken, aoi * prob, rx, ry, rx.abs() + ry.abs(), other.clamp(max=_OTHER_CAP),
                me[:, 2:3].expand(b, d), me[:, 3:4].expand(b, d), dx[None].expand(b, d), dy[None].expand(b, d)]
        return torch.stack(cols, -1)

    def move_distances(self, s: torch.Tensor, per_uav: tuple | None = None) -> torch.Tensor:
        """(B, 2, D, 5): L1_dm, then L2_dm, of the module docstring (``move_features`` only)."""
        _, _, me = self._per_uav(s) if per_uav is None else per_uav
        after = me[:, None, 0:2] + self.move_steps[None]  # (B, 5, 2)
        ox = self.device_cells[None, :, 0, None] - after[:, None, :, 0]  # (B, D, 5)
        oy = self.device_cells[None, :, 1, None] - after[:, None, :, 1]
        return torch.stack([ox.abs() + oy.abs(), ox * ox + oy * oy], 1)

    def inputs(self, s: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """What :meth:`rows` derives from ``s`` without parameters: phi_d(s) and, with ``move_features``,
        the post-move distances. A batch of states and next states can share one call (update.py)."""
        per_uav = self._per_uav(s)
        return self.features(s, per_uav), self.move_distances(s, per_uav) if self.move_features else None

    def same_inputs(self, other: DeviceQNetwork) -> bool:
        """Whether :meth:`inputs` of ``other`` equal this network's for every state (same buffers)."""
        return (self.move_features == other.move_features and torch.equal(self.device_cells, other.device_cells)
                and (not self.move_features or torch.equal(self.move_steps, other.move_steps)))

    def rows(self, s: torch.Tensor, inputs: tuple | None = None) -> torch.Tensor:
        """The head's outputs for every row (B, D + 1, 5), row 0 'nobody'; decomposed: (B, D + 1, 15),
        [serve | skip | glob]. The move term (``move_features``) is already on the device rows' serve values.
        ``inputs``: :meth:`inputs` of ``s``, if already computed."""
        c = self.ctx(s)
        phi, moves = self.inputs(s) if inputs is None else inputs
        none = torch.zeros_like(phi[:, :1])  # the virtual device 'nobody': only the deciding UAV's Delta, away
        none[..., 8:10] = phi[:, :1, 8:10]
        e = torch.relu(self.enc(torch.cat([none, phi], 1)) + c[:, None, :])  # (B, D + 1, h)
        q = self.head(e)
        if self.move_features:  # on the device rows' serve values only: 'nobody' serves no one
            k = self.move_coef(e[:, 1:])  # (B, D, 2)
            move = k[..., 0:1] * moves[:, 0] + k[..., 1:2] * moves[:, 1]  # (B, D, 5)
            q = q + nn.functional.pad(move, (0, q.shape[2] - 5, 1, 0))  # zeros: 'nobody', skip and glob
        return q

    def forward(self, s: torch.Tensor) -> torch.Tensor:
        if s.dim() == 1:  # one state, as QNetwork accepts
            return self.forward(s[None])[0]
        return self.values(self.rows(s))

    def values(self, q: torch.Tensor) -> torch.Tensor:
        """Q(s, .) (B, 5 (D + 1)) from :meth:`rows`."""
        if self.decomposed:
            return self.total(q)
        return q.reshape(q.shape[0], 5 * (self.n_devices + 1))

    def total(self, q: torch.Tensor) -> torch.Tensor:
        """Q(s, .) (B, 5 (D + 1)) from :meth:`rows`: Q(s, (d', m)) = sum_d skip_d(m) + glob_d'(m), plus
        serve_d'(m) - skip_d'(m) when d' is a device."""
        serve, skip, glob = q[..., :5], q[..., 5:10], q[..., 10:]
        total = glob + skip[:, 1:].sum(1, keepdim=True)
        total = torch.cat([total[:, :1], total[:, 1:] + serve[:, 1:] - skip[:, 1:]], 1)
        return total.reshape(q.shape[0], 5 * (self.n_devices + 1))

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

    def numpy_forward(self):
        """A function x -> Q(x, .) for one float32 state, on numpy *views* of the parameters
        (so it follows the optimiser's in-place updates, :func:`~policies.dqn.layers.linear_views`).

        Written for few numpy calls (each costs ≈ 1 µs here, more than its arithmetic at D ≈ 10): the
        per-device columns go into one preallocated block, and the features that are the same for
        every device (the deciding UAV's Δ and away flag) or constant (the device cells) enter the
        encoder as one vector and one matrix product instead of as columns. What depends only on a
        UAV's cell and the network's device cells (the offsets, the Manhattan distances, and the
        post-move distances) is computed once per cell and kept, with the same operations; so the
        parameters are followed, but the device cells and move steps (buffers) are those of the time the
        function is built (build it after ``load_state_dict``, as training and ``DqnPolicy`` do).
        """
        net, lay = self, self.layout
        d, u = net.n_devices, net.n_uavs
        dev = net.device_cells.numpy()
        (c1, cb1), (c2, cb2) = linear_views(net.ctx)
        we, be = net.enc.weight.detach().numpy().T, net.enc.bias.detach().numpy()
        w_var, w_delta, w_away, w_cells = we[:8], we[8], we[9], we[10:12]
        (h1, hb1), (h2, hb2), (h3, hb3) = linear_views(net.head)
        relu, dot = np.maximum, np.dot  # np.dot: the same BLAS call as `@` without the ufunc dispatch
        o_pos, o_delta, o_away, o_turn, o_taken = (lay.pos.start, lay.delta.start, lay.away.start, lay.turn.start,
                                                    lay.taken.start)
        s_aoi, s_prob = lay.aoi, lay.prob
        phi = np.empty((8, d), dtype=np.float32)  # rows: the first 8 features of the module docstring
        pre = np.empty((d + 1, we.shape[1]), dtype=np.float32)  # encoder input of 'nobody' (row 0) and the devices
        moves, decomposed = net.move_features, net.decomposed
        if moves:
            mk, mkb = net.move_coef.weight.detach().numpy().T, net.move_coef.bias.detach().numpy()
            steps = net.move_steps.numpy()
            dev_m = np.ascontiguousarray(dev[:, None, :] - steps[None])  # (D, 5, 2): device minus move, per pair

        at_cell: dict[bytes, tuple] = {}  # a UAV position's constants (below), by the position's float32 bytes

        def cell(p: np.ndarray) -> tuple:
            """For a UAV at position p (2,): device offsets dev - p (D, 2), their Manhattan lengths (D,),
            and with the move term the post-move Manhattan and squared distances (D, 5)."""
            key = p.tobytes()
            hit = at_cell.get(key)
            if hit is None:
                rel = dev - p
                hit = (rel, np.abs(rel).sum(1))
                if moves:
                    off = dev_m - p  # (D, 5, 2)
                    hit += (np.abs(off).sum(-1), (off * off).sum(-1))
                at_cell[key] = hit
            return hit

        def forward(x: np.ndarray) -> np.ndarray:
            pos = x[o_pos:o_delta].reshape(u, 2)
            turn = x[o_turn:o_taken]
            me = cell(dot(turn, pos))
            phi[0] = x[s_aoi]
            phi[1] = x[s_prob]
            phi[2] = x[o_taken:]
            np.multiply(phi[0], phi[1], out=phi[3])
            phi[4:6] = me[0].T
            phi[6] = me[1]
            # the nearest other UAV: the deciding one's own distance + 4 exceeds the cap of 2, so it never counts
            others = [cell(pos[v])[1] for v in range(u) if not turn[v]]
            if not others:
                phi[7] = _OTHER_CAP
            else:
                np.minimum(np.minimum.reduce(others) if len(others) > 1 else others[0], _OTHER_CAP, out=phi[7])
            c = dot(relu(dot(x, c1) + cb1, 0.0), c2) + cb2
            shared = c + be + dot(turn, x[o_delta:o_away]) * w_delta + dot(turn, x[o_away:o_turn]) * w_away
            pre[0] = shared  # 'nobody': all its features are 0 but Delta and away, which 'shared' holds
            pre[1:] = dot(phi.T, w_var) + dot(dev, w_cells) + shared
            e = relu(pre, 0.0)
            q = dot(relu(dot(relu(dot(e, h1) + hb1, 0.0), h2) + hb2, 0.0), h3) + hb3  # (D + 1, 5), or (D + 1, 15) decomposed
            if moves:
                k = dot(e[1:], mk) + mkb  # (D, 2)
                q[1:, :5] += me[2] * k[:, :1] + me[3] * k[:, 1:]
            if decomposed:  # DeviceQNetwork.total for one state
                total = q[:, 10:] + q[1:, 5:10].sum(0)
                total[1:] += q[1:, :5] - q[1:, 5:10]
                return total.ravel()
            return q.ravel()

        return forward
