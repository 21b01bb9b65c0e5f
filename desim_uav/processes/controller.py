"""The controller: the slot clock that asks the policy and applies its actions.

At each slot boundary t (after URGENT boundary events such as event toggles
and UAV arrivals have settled) the controller

1. draws the device activity W(t) from the current events S(t);
2. recalls every UAV whose next slot of service could strand it;
3. hands the policy an :class:`~desim_uav.observation.Observation`;
4. applies the returned (device, move) per UAV: conflicts, moves, battery,
   deliveries, transmit powers (UAV or direct-to-BS), AoI and regret;
5. writes the slot's row into the :class:`~desim_uav.recorder.RunRecord`.

Slots between two SimPy events are run back to back. Every other process
(event chains, UAV recharging cycles) sleeps on a timeout whose time is in
the event queue, so between ``env.now`` and ``env.peek()`` nothing but the
controller can change the world, and waking the controller once per slot in
that stretch would give exactly the same run. The one thing the controller
itself sets off is a recall: the UAV's process must see it at the slot it
happens, so a stretch stops before a slot that recalls a UAV (the controller
sleeps until that slot) and right after it (so the UAV's process can schedule
its arrival).
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass

import numpy as np

from desim_uav.errors import PolicyError
from desim_uav.model.grid import MOVES
from desim_uav.observation import Observation
from desim_uav.processes.uav import SERVICE, TRANSIT


@dataclass(frozen=True)
class SlotRules:
    """What the scenario fixes about a slot's bookkeeping, handed to the :class:`Controller` once
    (docs/MODEL.md#aoi-reset, #initial-aoi, #idle-regret, #conflicts, #bs-observes)."""

    a_max: int
    initial_aoi: int
    reset_on_schedule: bool
    idle_regret: bool
    duplicate_is_error: bool
    off_grid_is_error: bool
    seen_only_served: bool
    spacing_m: float

    @classmethod
    def of(cls, sc) -> SlotRules:
        return cls(
            a_max=sc.aoi.a_max,
            initial_aoi=int(sc.aoi.initial),
            reset_on_schedule=sc.aoi.reset == "schedule",
            idle_regret=sc.reward.idle_regret,
            duplicate_is_error=sc.conflicts.duplicate_device == "error",
            off_grid_is_error=sc.conflicts.off_grid_move == "error",
            seen_only_served=sc.observation.history == "served",
            spacing_m=sc.grid.spacing_m,
        )


class Controller:
    """Runs the slots of one simulation; see the module docstring for the order of work.

    It is also the observation's live source (:meth:`field`, :meth:`values`):
    the AoI is kept as a Python list ``A``, and the policy's numpy views are
    built only when it reads them. A stepped run (an external agent) talks to it through
    :attr:`observation`, :attr:`awaiting`, :meth:`decide`, :meth:`last_slot`,
    :meth:`last_slot_devices`, :meth:`activity` and :meth:`conflicts`, nothing else.
    """

    def __init__(self, env, rules: SlotRules, world, uavs, traffic, policy, predictor, record,
                 progress=None) -> None:
        w = world
        self.env = env
        self.uavs = uavs
        self.traffic = traffic
        self.policy = policy
        self.predictor = predictor
        self.record = record
        self.progress = progress
        self.log = record.log()
        D, U = w.n_devices, w.n_uavs
        self.D, self.U = D, U
        self.cells = w.cells
        self.a_max = rules.a_max
        self.reset_on_schedule = rules.reset_on_schedule
        self.idle_regret = rules.idle_regret
        self.dup_error = rules.duplicate_is_error
        self.offgrid_error = rules.off_grid_is_error
        self.seen_only_served = rules.seen_only_served
        # the stationary predictor ignores what the BS saw: skip building W(t) as an array for it
        self.feed_predictor = getattr(self.predictor, "name", None) != "stationary"
        # a genie-type predictor reads the slot's true activity
        self.predictor_truth = bool(getattr(self.predictor, "needs_truth", False))
        costs = w.costs
        self.fly, self.hover = costs.fly, costs.hover
        tables = w.tables
        self.serve_fly, self.serve_hover = tables["serve_fly"], tables["serve_hover"]
        self.power_uav, self.power_bs = tables["power_uav"], tables["power_bs"]
        self.privileged = bool(getattr(self.policy, "privileged", False))
        #: A_d after the last slot, eq. (AoI_update)
        self.A: list[int] = [rules.initial_aoi] * D
        self.w: list[bool] = []
        self.prob = None
        self._prob_src = None
        self._prob_list: list[float] = []
        # the valid-move table, indexed by grid cell
        n = self.cells
        self._valid_lists = w.tables["valid_moves"]
        self.valid_table = np.array(self._valid_lists, dtype=bool)
        self._origin = (n - 1) / 2.0
        self._spacing = rules.spacing_m
        self.obs = Observation(0, source=self, truth=self.privileged)
        self.invalid_moves = 0
        self.duplicates = 0
        #: in stepped mode, the event an external agent succeeds with its action
        self.pending = None

    # -- the process ---------------------------------------------------------------------
    def run(self, slots: int) -> Generator:
        env = self.env
        t = 0
        while t < slots:
            now = env.now
            horizon = env.peek()  # the next instant another process can change the world
            t = self._run_slots(t, slots if horizon >= slots else int(horizon))
            yield env.timeout(t - now)
        self.log.finish()

    def _recall_due(self) -> bool:
        for uav in self.uavs:
            if uav.mode == SERVICE and uav.needs_recall():
                return True
        return False

    def _run_slots(self, t: int, end: int) -> int:
        """Run slot ``t`` (= env.now) and the slots after it before ``end``; return the next slot."""
        step, recall_due, progress = self.step, self._recall_due, self.progress
        due = recall_due()
        while True:
            step(t, due)
            if progress is not None and (t & 1023) == 1023:
                progress(t + 1)
            t += 1
            if due or t >= end:
                return t
            due = recall_due()
            if due:
                return t

    def run_stepped(self, slots: int) -> Generator:
        """The controller for an external agent (the Gymnasium and PettingZoo adapters).

        Before each slot it sets :attr:`pending` to a fresh event and waits on
        it; the agent reads :attr:`observation` and hands the (U, 2) action to
        :meth:`decide`. One slot per decision, otherwise the same work in the same
        order as :meth:`run`, so a policy driven through the adapter gives the
        same record as the same policy inside :meth:`run` (tested).
        """
        env = self.env
        for t in range(slots):
            w, n_active = self.begin(t, self._recall_due())
            self.pending = env.event()
            action = yield self.pending
            self._apply(t, action, w, n_active)
            yield env.timeout(1)
        self.log.finish()

    # -- what a stepped run reads and does -----------------------------------------------
    @property
    def observation(self) -> Observation:
        """The current slot's observation (the policies' view)."""
        return self.obs

    @property
    def awaiting(self) -> bool:
        """Whether a stepped run waits for :meth:`decide`."""
        return self.pending is not None

    def decide(self, action) -> None:
        """Hand the waiting slot its (U, 2) action; the slot runs when SimPy next steps."""
        ev = self.pending
        if ev is None:
            raise RuntimeError("no decision is pending: call start() first, or the run is over")
        self.pending = None
        ev.succeed(action)

    def last_slot(self) -> tuple[float, float, int]:
        """The last slot's (sum of A_d(t), sum of P_d in W, regret R(t))."""
        aoi_sum, power_sum, regret = self.log.scalars[-1][:3]
        return aoi_sum, power_sum, regret

    def last_slot_devices(self) -> tuple[list[int], list[int], list[float], list[int], int]:
        """The last slot's A_d(t), the devices that delivered, their P_d in W, the devices scheduled and
        the resources omega_t counts."""
        return self.A, self.last_delivered, self.last_powers, self.last_taken, self.last_resources

    def activity(self) -> list[bool]:
        """The current slot's true activity W(t)."""
        return self.w

    def conflicts(self) -> tuple[int, int]:
        """(moves off the grid, devices picked twice) so far."""
        return self.invalid_moves, self.duplicates

    # -- one slot ---------------------------------------------------------------------
    def step(self, t: int, recall: bool = True) -> None:
        """Run slot ``t``; ``recall=False`` says no UAV needs recalling (already checked)."""
        w, n_active = self.begin(t, recall)
        action, _ = self.policy.predict(self.obs)
        self._apply(t, action, w, n_active)

    def begin(self, t: int, recall: bool = True) -> tuple[list[bool], int]:
        """The decision point of slot ``t``: draw W(t), recall UAVs, predict, refresh the observation."""
        self.w, n_active = w, n_active = self.traffic.draw_list()
        if recall:
            for uav in self.uavs:
                if uav.mode == SERVICE and uav.needs_recall():
                    uav.recall()
        self.prob = self.predictor.prob(np.array(w, dtype=float)) if self.predictor_truth else self.predictor.prob()
        self.obs.refresh(t)
        return w, n_active

    def _apply(self, t: int, action, w: list[bool], n_active: int) -> None:
        U, D = self.U, self.D
        try:
            shape = action.shape
        except AttributeError:
            action = np.asarray(action)
            shape = action.shape
        if shape != (U, 2):
            raise PolicyError(
                f"policy {getattr(self.policy, 'name', '?')!r} returned an action of shape "
                f"{shape}; expected ({U}, 2): (device or -1, move) per UAV"
            )
        taken: list[int] = []
        delivered: list[int] = []
        powers: list[float] = []
        uav_rows = []
        cells = self.cells
        uavs = self.uavs
        u = 0
        for dev, mv in action.tolist():
            uav = uavs[u]
            delivering = False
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
                    delivering = w[dev]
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
                    powers.append(self.power_uav[dev][x][y])
                    delivered.append(dev)
                else:
                    cost = self.fly if mv else self.hover
                uav.battery = battery = uav.battery - cost
                uav_rows.append((dev, x, y, battery, mode, cost, False))
            else:
                cost = uav.transit_step() if mode == TRANSIT else 0
                if delivering:
                    powers.append(self.power_bs[dev])
                    delivered.append(dev)
                x, y = uav.cell
                uav_rows.append((dev, x, y, uav.battery, mode, cost, dev != -1))
            u += 1

        # AoI, eq. (AoI_update), with the reset rule of aoi.reset
        a_max = self.a_max
        self.A = A = [a + 1 if a < a_max else a_max for a in self.A]
        for d in taken if self.reset_on_schedule else delivered:
            A[d] = 1
        resources = U if self.idle_regret else len(taken)
        self.log.slot(t, A, w, self.traffic.S, taken, delivered, powers, n_active, uav_rows, resources)
        # the slot's per-device terms (EnvCore.reward_parts)
        self.last_taken, self.last_delivered, self.last_powers, self.last_resources = taken, delivered, powers, resources
        if self.feed_predictor:
            wa = np.array(w, dtype=bool)
            if self.seen_only_served:
                seen = np.zeros(D, bool)
                seen[taken] = True
                self.predictor.update(wa, seen)
            else:
                self.predictor.update(wa, None)

    # -- the observation's live source -------------------------------------------------------
    def field(self, key: str):
        """Build one field of the current slot's observation as a read-only numpy array."""
        uavs = self.uavs
        if key == "aoi":
            out = np.array(self.A, dtype=np.int64)
        elif key == "prob":
            return self.prob
        elif key == "active":
            if not self.privileged:
                return None
            out = np.array(self.w, dtype=bool)
        elif key == "uav_cell":
            out = np.array([u.cell for u in uavs], dtype=np.int64)
        elif key == "uav_xy":
            out = (self.obs.uav_cell - self._origin) * self._spacing
        elif key == "battery":
            out = np.array([u.battery for u in uavs], dtype=np.int64)
        elif key == "delta":
            out = np.array([u.delta for u in uavs], dtype=np.int64)
        elif key == "away":
            out = np.array([u.mode != SERVICE for u in uavs], dtype=bool)
        elif key == "valid_moves":
            cell = self.obs.uav_cell
            out = self.valid_table[cell[:, 0], cell[:, 1]]
        else:
            raise AttributeError(f"no observation field {key!r}")
        out.setflags(write=False)
        return out

    def values(self, key: str):
        """The same field as :meth:`field`, as fresh Python lists (UAV cells as tuples)."""
        uavs = self.uavs
        if key == "aoi":
            return self.A[:]
        if key == "prob":
            p = self.prob
            if p is not self._prob_src or p.flags.writeable:
                self._prob_src, self._prob_list = p, p.tolist()
            return self._prob_list[:]
        if key == "active":
            return self.w[:] if self.privileged else None
        if key == "uav_cell":
            return [u.cell for u in uavs]
        if key == "away":
            return [u.mode != SERVICE for u in uavs]
        if key == "battery":
            return [u.battery for u in uavs]
        if key == "delta":
            return [u.delta for u in uavs]
        if key == "uav_xy":
            o, s = self._origin, self._spacing
            return [((x - o) * s, (y - o) * s) for x, y in (u.cell for u in uavs)]
        if key == "valid_moves":
            vl = self._valid_lists
            return [vl[x][y][:] for x, y in (u.cell for u in uavs)]
        raise AttributeError(f"no observation field {key!r}")


_MOVES = [tuple(int(v) for v in m) for m in MOVES]
