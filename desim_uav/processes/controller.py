"""The controller: the slot clock that asks the policy and applies its actions.

At each slot boundary t (after URGENT boundary events such as event toggles
and UAV arrivals have settled) the controller

1. draws the device activity W(t) from the current events S(t);
2. recalls every UAV whose next slot of service could strand it;
3. hands the policy an :class:`~desim_uav.observation.Observation`;
4. applies the returned (device, move) per UAV: conflicts, moves, battery,
   deliveries, transmit powers (UAV or direct-to-BS), AoI and regret;
5. writes the slot's row into the :class:`~desim_uav.recorder.RunRecord`.
"""

from __future__ import annotations

from collections.abc import Generator

import numpy as np

from desim_uav.errors import PolicyError
from desim_uav.model.grid import MOVES, valid_move_mask
from desim_uav.observation import Observation
from desim_uav.processes.uav import SERVICE, TRANSIT


class Controller:
    """Runs the slots of one simulation; see the module docstring for the order of work."""

    def __init__(self, sim) -> None:
        self.sim = sim
        w = sim.world
        sc = w.scenario
        self.env = sim.env
        self.uavs = sim.uavs
        self.traffic = sim.traffic
        self.policy = sim.policy
        self.predictor = sim.predictor
        self.record = sim.record
        self.log = sim.record.log()
        D, U = w.n_devices, w.n_uavs
        self.D, self.U = D, U
        self.cells = w.cells
        self.a_max = sc.aoi.a_max
        self.reset_on_schedule = sc.aoi.reset == "schedule"
        self.dup_error = sc.conflicts.duplicate_device == "error"
        self.offgrid_error = sc.conflicts.off_grid_move == "error"
        self.seen_only_served = sc.observation.history == "served"
        costs = w.costs
        self.fly, self.hover = costs.fly, costs.hover
        self.serve_fly, self.serve_hover = costs.serve_fly.tolist(), costs.serve_hover.tolist()
        self.power_uav, self.power_bs = w.power_uav, w.power_bs
        self.privileged = bool(getattr(self.policy, "privileged", False))
        self.A = np.full(D, sc.aoi.initial, dtype=np.int64)
        # the valid-move table, indexed by grid cell
        n = self.cells
        self.valid_table = np.array(
            [[valid_move_mask((x, y), n) for y in range(n)] for x in range(n)], dtype=bool
        )
        self._origin = (n - 1) / 2.0
        self._spacing = sc.grid.spacing_m
        self.obs = Observation(t=0, aoi=_readonly(self.A), prob=np.zeros(D), uav_source=self._uav_field)
        self.invalid_moves = 0
        self.duplicates = 0

    def run(self, slots: int) -> Generator:
        env = self.env
        step = self.step
        progress = self.sim.progress
        for t in range(slots):
            step(t)
            if progress is not None and (t & 1023) == 1023:
                progress(t + 1)
            yield env.timeout(1)
        self.log.finish()

    # -- one slot ---------------------------------------------------------------------
    def step(self, t: int) -> None:
        w = self.traffic.draw()
        for uav in self.uavs:
            if uav.mode == SERVICE and uav.needs_recall():
                uav.recall()
        self.obs.refresh(t, self.predictor.prob(), w if self.privileged else None)
        action, _ = self.policy.predict(self.obs)
        self._apply(t, action, w)

    def _uav_field(self, key: str) -> np.ndarray:
        """Build one UAV field of the observation (called lazily, once per slot)."""
        uavs = self.uavs
        if key == "uav_cell":
            out = np.array([u.cell for u in uavs], dtype=np.int64)
        elif key == "uav_xy":
            out = (self.obs.uav_cell - self._origin) * self._spacing
        elif key == "battery":
            out = np.array([u.battery for u in uavs], dtype=np.int64)
        elif key == "delta":
            out = np.array([u.delta for u in uavs], dtype=np.int64)
        elif key == "away":
            out = np.array([u.mode != SERVICE for u in uavs], dtype=bool)
        else:  # valid_moves
            cell = self.obs.uav_cell
            out = self.valid_table[cell[:, 0], cell[:, 1]]
        out.setflags(write=False)
        return out

    def _apply(self, t: int, action, w: np.ndarray) -> None:
        U, D = self.U, self.D
        try:
            pairs = action.tolist()
        except AttributeError:
            pairs = np.asarray(action).tolist()
        if len(pairs) != U or any(len(p) != 2 for p in pairs):
            raise PolicyError(
                f"policy {getattr(self.policy, 'name', '?')!r} returned an action of shape "
                f"{np.shape(action)}; expected ({U}, 2): (device or -1, move) per UAV"
            )
        taken: list[int] = []
        delivered: list[int] = []
        powers: list[float] = []
        uav_rows = []
        cells = self.cells
        for u, (dev, mv) in enumerate(pairs):
            uav = self.uavs[u]
            if dev != -1:
                if not 0 <= dev < D:
                    raise PolicyError(f"UAV {u} scheduled device {dev}; devices are 0..{D - 1} or -1")
                if dev in taken:
                    if self.dup_error:
                        raise PolicyError(f"slot {t}: UAV {u} scheduled device {dev}, already taken")
                    self.duplicates += 1
                    dev = -1
                else:
                    taken.append(dev)
            delivering = dev != -1 and w[dev]
            mode = uav.mode
            if mode == SERVICE:
                if not 0 <= mv < 5:
                    raise PolicyError(f"UAV {u} returned move {mv}; moves are 0..4")
                x, y = uav.cell
                if mv:
                    dx, dy = _MOVES[mv]
                    nx, ny = x + dx, y + dy
                    if 0 <= nx < cells and 0 <= ny < cells:
                        x, y = nx, ny
                        uav.cell = (x, y)
                    else:
                        if self.offgrid_error:
                            raise PolicyError(f"slot {t}: UAV {u} move {mv} leaves the grid at {uav.cell}")
                        self.invalid_moves += 1
                        mv = 0
                if delivering:
                    cost = (self.serve_fly if mv else self.serve_hover)[x][y]
                    powers.append(self.power_uav[dev, x, y])
                else:
                    cost = self.fly if mv else self.hover
                uav.battery -= cost
                direct = False
            else:
                cost = uav.transit_step() if mode == TRANSIT else 0
                direct = dev != -1
                if delivering:
                    powers.append(self.power_bs[dev])
            if delivering:
                delivered.append(dev)
            uav_rows.append((dev, uav.cell[0], uav.cell[1], uav.battery, uav.mode, cost, direct))

        # AoI, eq. (AoI_update), with the reset rule of aoi.reset
        A = self.A
        np.add(A, 1, out=A)
        np.minimum(A, self.a_max, out=A)
        for d in taken if self.reset_on_schedule else delivered:
            A[d] = 1
        n_active = int(np.count_nonzero(w))
        self.log.slot(t, A, w, taken, delivered, powers, n_active, uav_rows, self.traffic.S)
        if self.seen_only_served:
            seen = np.zeros(D, bool)
            seen[taken] = True
            self.predictor.update(w, seen)
        else:
            self.predictor.update(w, None)


_MOVES = [tuple(int(v) for v in m) for m in MOVES]


def _readonly(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.setflags(write=False)
    return v
