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
        self.serve_fly, self.serve_hover = costs.serve_fly, costs.serve_hover
        self.power_uav, self.power_bs = w.power_uav, w.power_bs
        self.privileged = bool(getattr(self.policy, "privileged", False))
        self.A = np.full(D, sc.aoi.initial, dtype=np.int64)
        # the valid-move table, indexed by grid cell
        n = self.cells
        self.valid_table = np.array(
            [[valid_move_mask((x, y), n) for y in range(n)] for x in range(n)], dtype=bool
        )
        self._cell = np.zeros((U, 2), np.int64)
        self._xy = np.zeros((U, 2))
        self._battery = np.zeros(U, np.int64)
        self._delta = np.zeros(U, np.int64)
        self._away = np.zeros(U, bool)
        self._valid = np.zeros((U, 5), bool)
        self._origin = (n - 1) / 2.0
        self._spacing = sc.grid.spacing_m
        self.obs = Observation(
            t=0,
            aoi=_readonly(self.A),
            prob=np.zeros(D),
            uav_cell=_readonly(self._cell),
            uav_xy=_readonly(self._xy),
            battery=_readonly(self._battery),
            delta=_readonly(self._delta),
            away=_readonly(self._away),
            valid_moves=_readonly(self._valid),
            active=None,
        )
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

    # -- one slot ---------------------------------------------------------------------
    def step(self, t: int) -> None:
        w = self.traffic.draw()
        obs = self.obs
        for u, uav in enumerate(self.uavs):
            if uav.mode == SERVICE and uav.needs_recall():
                uav.recall()
            cell = uav.cell
            self._cell[u] = cell
            self._battery[u] = uav.battery
            self._delta[u] = uav.delta
            self._away[u] = uav.mode != SERVICE
            self._valid[u] = self.valid_table[cell]
        np.multiply(self._cell - self._origin, self._spacing, out=self._xy)
        obs.t = t
        obs.prob = self.predictor.prob()
        obs.active = w if self.privileged else None
        action, _ = self.policy.predict(obs)
        self._apply(t, np.asarray(action), w)

    def _apply(self, t: int, action: np.ndarray, w: np.ndarray) -> None:
        rec = self.record.arrays
        U, D = self.U, self.D
        if action.shape != (U, 2):
            raise PolicyError(
                f"policy {getattr(self.policy, 'name', '?')!r} returned an action of shape "
                f"{action.shape}; expected ({U}, 2): (device or -1, move) per UAV"
            )
        taken: list[int] = []
        delivered: list[int] = []
        power_sum = 0.0
        full = self.record.full
        for u in range(U):
            dev = int(action[u, 0])
            mv = int(action[u, 1])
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
            delivering = dev != -1 and bool(w[dev])
            if uav.mode == SERVICE:
                if not 0 <= mv < 5:
                    raise PolicyError(f"UAV {u} returned move {mv}; moves are 0..4")
                x, y = uav.cell
                if mv:
                    nx, ny = x + int(MOVES[mv, 0]), y + int(MOVES[mv, 1])
                    if 0 <= nx < self.cells and 0 <= ny < self.cells:
                        x, y = nx, ny
                    else:
                        if self.offgrid_error:
                            raise PolicyError(f"slot {t}: UAV {u} move {mv} leaves the grid at {uav.cell}")
                        self.invalid_moves += 1
                        mv = 0
                    uav.cell = (x, y)
                if delivering:
                    cost = int((self.serve_fly if mv else self.serve_hover)[x, y])
                    p = float(self.power_uav[dev, x, y])
                else:
                    cost = self.fly if mv else self.hover
                uav.pay(cost)
            else:
                cost = uav.transit_step() if uav.mode == TRANSIT else 0
                rec["direct"][t, u] = dev != -1
                if delivering:
                    p = float(self.power_bs[dev])
            if delivering:
                delivered.append(dev)
                power_sum += p
                if full:
                    rec["tx_power_w"][t, dev] = p
            rec["served"][t, u] = dev
            rec["uav_cell"][t, u] = uav.cell
            rec["battery"][t, u] = uav.battery
            rec["mode"][t, u] = uav.mode
            rec["cost"][t, u] = cost

        # AoI, eq. (AoI_update), with the reset rule of aoi.reset
        A = self.A
        A += 1
        np.minimum(A, self.a_max, out=A)
        for d in taken if self.reset_on_schedule else delivered:
            A[d] = 1
        n_active = int(np.count_nonzero(w))
        n_taken = len(taken)
        n_deliv = len(delivered)
        # regret R(t) = min(omega, eta): resources on inactive devices vs active devices unserved
        rec["regret"][t] = min(n_taken - n_deliv, n_active - n_deliv)
        rec["aoi_sum"][t] = A.sum()
        rec["power_sum_w"][t] = power_sum
        rec["deliveries"][t] = n_deliv
        rec["scheduled"][t] = n_taken
        rec["active_count"][t] = n_active
        if full:
            rec["S"][t] = self.traffic.S
            rec["W"][t] = w
            rec["A"][t] = A
        if self.seen_only_served:
            seen = np.zeros(D, bool)
            seen[taken] = True
            self.predictor.update(w, seen)
        else:
            self.predictor.update(w, None)


def _readonly(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.setflags(write=False)
    return v
