"""A deliberately naive SimPy model of the same slots: the yardstick of ``desim-uav bench``.

Every event chain, every device and every UAV is its own process that wakes
every slot, and a controller process sits between them, so a slot costs
K + D + U + 1 SimPy events (the main simulator wakes only at toggles and
arrivals and runs the slots between them back to back). At each slot the
processes run in the order they were started:

1. the K chains step their Markov state S_k(t) (eq. (State_Matrix));
2. the D devices age their AoI with last slot's outcome (eq. (AoI_update))
   and draw w_d(t) (eq. (activation_Prop));
3. the controller logs last slot, recalls UAVs that must go home, builds a
   fresh :class:`~desim_uav.observation.Observation` of numpy arrays and asks
   the policy;
4. the U UAVs fly, pay their battery, deliver, or fly home and charge.

It runs the same policy objects through the same interface, with the
stationary predictor and the default conflict rules (first pick wins,
off-grid moves hover). It is NOT bit-identical to the main simulator: the
chains draw one uniform per slot and each device has its own stream, so the
traces differ seed by seed, but the model is the same and long-run metrics
(ergodic AoI, power, regret) agree statistically (within a few per cent on
long runs).
"""

from __future__ import annotations

import numpy as np
import simpy

from desim_uav.model.grid import MOVES, path_to_nearest_depot, valid_move_mask
from desim_uav.recorder import RunRecord
from desim_uav.simulation import record_meta
from desim_uav.streams import stream
from desim_uav.world import World

SERVICE, TRANSIT, CHARGING = 0, 1, 2


class NaiveModel:
    """One replication of the naive model; :meth:`run` returns a :class:`RunRecord`."""

    def __init__(self, world: World, policy, slots: int):
        from desim_uav.simulation import policy_context

        self.world = w = world
        sc = w.scenario
        self.slots = int(slots)
        self.env = simpy.Environment()
        self.policy = policy
        policy.reset(seed=w.seed, context=policy_context(w))
        D, U, K = w.n_devices, w.n_uavs, w.n_events
        self.D, self.U, self.K = D, U, K
        self.S = [False] * K
        self.W = [False] * D
        self.A = [sc.aoi.initial] * D
        self.served = [False] * D  # delivered (or scheduled, with aoi.reset = "schedule") last slot
        self.action = [(-1, 0)] * U
        self.taken: list[int] = []
        self.delivered: list[int] = []
        self.powers: list[float] = []
        self.n_active = 0
        self.prob = np.array(w.stationary_activity, dtype=float)
        self.record = RunRecord.allocate(self.slots, D, U, K, False)
        self.record.meta.update(record_meta(w, policy, "stationary"), model="naive")
        self.uavs = [
            {"cell": tuple(int(c) for c in w.start_cells[u]), "battery": sc.uav.battery_quanta,
             "mode": SERVICE, "path": [], "charge_left": 0, "trips": 0}
            for u in range(U)
        ]
        for k in range(K):
            self.env.process(self.chain(k))
        for d in range(D):
            self.env.process(self.device(d))
        self.env.process(self.controller())
        for u in range(U):
            self.env.process(self.uav(u))

    def run(self) -> RunRecord:
        self.env.run(until=self.slots + 1)  # the controller logs slot T-1 at T
        self.record.meta["recharge_trips"] = [u["trips"] for u in self.uavs]
        return self.record

    # -- processes, in the order they run within a slot ----------------------------------
    def chain(self, k: int):
        """S_k: stationary start, then P(off->on) = eps_on, P(on->off) = eps_off each slot."""
        w = self.world
        rng = stream(w.seed, "events", k)
        on, off = float(w.eps_on[k]), float(w.eps_off[k])
        self.S[k] = bool(rng.random() < on / (on + off))
        yield self.env.timeout(1)
        while True:
            if rng.random() < (off if self.S[k] else on):
                self.S[k] = not self.S[k]
            yield self.env.timeout(1)

    def device(self, d: int):
        """Device d: age its AoI with last slot's outcome, then draw w_d(t) given S(t)."""
        w = self.world
        rng = stream(w.seed, "traffic", d)
        p = [float(x) for x in w.activation[d]]
        a_max = w.scenario.aoi.a_max
        first = True
        while True:
            if not first:
                self.A[d] = 1 if self.served[d] else min(self.A[d] + 1, a_max)
            first = False
            silent = 1.0
            for k in range(self.K):
                if self.S[k]:
                    silent *= 1.0 - p[k]
            self.W[d] = bool(rng.random() < 1.0 - silent)
            yield self.env.timeout(1)

    def controller(self):
        w = self.world
        sc = w.scenario
        env = self.env
        costs = w.costs
        n = w.cells
        origin, spacing = (n - 1) / 2.0, sc.grid.spacing_m
        on_schedule = sc.aoi.reset == "schedule"
        privileged = bool(getattr(self.policy, "privileged", False))
        from desim_uav.observation import Observation

        for t in range(self.slots + 1):
            if t > 0:
                self._log(t - 1)
            if t == self.slots:
                return
            for u in self.uavs:  # recall: one more slot of service could strand it
                x, y = u["cell"]
                steps = min(x, n - 1 - x) + min(y, n - 1 - y)
                if u["mode"] == SERVICE and u["battery"] - steps * costs.fly - costs.max_service - costs.fly < 0:
                    u["mode"] = TRANSIT
                    u["path"] = path_to_nearest_depot(u["cell"], n)
            cells = np.array([u["cell"] for u in self.uavs], dtype=np.int64)
            obs = Observation(
                t,
                np.array(self.A, dtype=np.int64),
                self.prob,
                np.array(self.W, dtype=bool) if privileged else None,
                uav_cell=cells,
                uav_xy=(cells - origin) * spacing,
                battery=np.array([u["battery"] for u in self.uavs]),
                delta=np.array(
                    [u["battery"] - (min(x, n - 1 - x) + min(y, n - 1 - y)) * costs.fly
                     for x, y in (u["cell"] for u in self.uavs)]
                ),
                away=np.array([u["mode"] != SERVICE for u in self.uavs]),
                valid_moves=np.array([valid_move_mask(u["cell"], n) for u in self.uavs]),
            )
            action, _ = self.policy.predict(obs)
            self.n_active = sum(self.W)
            self.action = [(int(a), int(m)) for a, m in np.asarray(action)]
            self.taken, self.delivered, self.powers = [], [], []
            for d in range(self.D):
                self.served[d] = False
            seen: set[int] = set()
            for i, (dev, mv) in enumerate(self.action):
                if dev != -1 and dev in seen:
                    self.action[i] = (-1, mv)  # first pick wins
                elif dev != -1:
                    seen.add(dev)
                    self.taken.append(dev)
                    if on_schedule:
                        self.served[dev] = True
            yield env.timeout(1)

    def uav(self, i: int):
        """UAV i: apply its action (service), or fly home / charge (away)."""
        w = self.world
        sc = w.scenario
        costs = w.costs
        n = w.cells
        on_schedule = sc.aoi.reset == "schedule"
        while self.env.now < self.slots:
            u = self.uavs[i]
            dev, mv = self.action[i]
            delivering = dev != -1 and self.W[dev]
            row = self.record.arrays
            mode = u["mode"]
            if mode == SERVICE:
                x, y = u["cell"]
                dx, dy = (int(v) for v in MOVES[mv])
                if mv and 0 <= x + dx < n and 0 <= y + dy < n:
                    x, y = x + dx, y + dy
                else:
                    mv = 0
                u["cell"] = (x, y)
                if delivering:
                    cost = int((costs.serve_fly if mv else costs.serve_hover)[x, y])
                    self.powers.append(float(w.power_uav[dev, x, y]))
                else:
                    cost = costs.fly if mv else costs.hover
                direct = False
            elif mode == TRANSIT:
                cost = 0
                if u["path"]:
                    u["cell"] = u["path"].pop(0)
                    cost = costs.fly
                direct = dev != -1
                if delivering:
                    self.powers.append(float(w.power_bs[dev]))
            else:
                cost = 0
                direct = dev != -1
                if delivering:
                    self.powers.append(float(w.power_bs[dev]))
            u["battery"] -= cost
            if delivering:
                self.delivered.append(dev)
                if not on_schedule:
                    self.served[dev] = True
            t = int(self.env.now)
            row["served"][t, i] = dev
            row["uav_cell"][t, i] = u["cell"]
            row["battery"][t, i] = u["battery"]
            row["mode"][t, i] = mode
            row["cost"][t, i] = cost
            row["direct"][t, i] = direct
            # the recharging trip: home one step per slot, then charging.duration_slots at the depot
            if mode == TRANSIT and not u["path"]:
                u["mode"] = CHARGING
                u["charge_left"] = sc.charging.duration_slots - (1 if cost == 0 else 0)
            elif mode == CHARGING:
                u["charge_left"] -= 1
            if u["mode"] == CHARGING and u["charge_left"] <= 0:
                u["mode"], u["battery"] = SERVICE, sc.uav.battery_quanta
                u["trips"] += 1
            yield self.env.timeout(1)

    def _log(self, t: int) -> None:
        a = self.record.arrays
        n_taken, n_deliv, n_active = len(self.taken), len(self.delivered), self.n_active
        a["aoi_sum"][t] = sum(self.A)
        a["power_sum_w"][t] = sum(self.powers)
        a["regret"][t] = min(n_taken - n_deliv, n_active - n_deliv)
        a["deliveries"][t] = n_deliv
        a["scheduled"][t] = n_taken
        a["active_count"][t] = n_active


def simulate_naive(world: World, policy, slots: int) -> RunRecord:
    """Run the naive model (see the module docstring) on a built world and return its record."""
    return NaiveModel(world, policy, slots).run()
