"""Assemble a world's SimPy processes and run them: scenario -> world -> processes -> record.

The core takes built objects (a :class:`~desim_uav.world.World`, a policy and a predictor); names,
files and policy specs are resolved above it, once, by :mod:`analysis.resolve`::

    from desim_uav.scenario import preset
    from desim_uav.simulation import simulate
    from desim_uav.world import build_world
    from policies import make_policy

    rec = simulate(build_world(preset("paper"), seed=1), make_policy("greedy"), slots=500, predictor="fa")
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import simpy

from desim_uav.errors import DesimError
from desim_uav.observation import Observation, PolicyContext
from desim_uav.policy import Policy
from desim_uav.prediction import Predictor, make_predictor
from desim_uav.processes.controller import Controller, SlotRules
from desim_uav.processes.event_chain import EventChain
from desim_uav.processes.traffic import DeviceTraffic
from desim_uav.processes.uav import Uav
from desim_uav.recorder import RunRecord, trips_started
from desim_uav.scenario import dump_toml
from desim_uav.scenario.validate import record_error
from desim_uav.streams import stream
from desim_uav.world import World


def policy_context(world: World) -> PolicyContext:
    sc = world.scenario
    return PolicyContext(
        n_devices=world.n_devices,
        n_uavs=world.n_uavs,
        cells=world.cells,
        spacing_m=sc.grid.spacing_m,
        a_max=sc.aoi.a_max,
        device_xy=world.device_xy,
        device_cell=world.device_cell,
        depots=world.depots,
        scenario=sc,
    )


_TOML_CACHE: dict[int, tuple[Any, str]] = {}


def _scenario_toml(sc) -> str:
    """``dump_toml(sc)``, once per scenario object (scenarios are frozen; a short episode would
    otherwise spend ≈ 0.5 ms of its setup writing the same text again)."""
    hit = _TOML_CACHE.get(id(sc))
    if hit is not None and hit[0] is sc:
        return hit[1]
    if len(_TOML_CACHE) > 64:
        _TOML_CACHE.clear()
    text = dump_toml(sc, with_docs=False)
    _TOML_CACHE[id(sc)] = (sc, text)
    return text


def record_meta(world: World, policy: Policy, predictor: Predictor) -> dict[str, Any]:
    """What a :class:`RunRecord` keeps about its run besides the per-slot arrays."""
    sc = world.scenario
    return dict(
        seed=world.seed,
        policy=getattr(policy, "name", type(policy).__name__),
        predictor=getattr(predictor, "name", predictor if isinstance(predictor, str) else type(predictor).__name__),
        scenario=sc.name,
        scenario_toml=_scenario_toml(sc),
        cells=world.cells,
        spacing_m=sc.grid.spacing_m,
        battery_j=sc.uav.battery_j,
        battery_quanta=sc.uav.battery_quanta,
        a_max=sc.aoi.a_max,
        warmup=sc.sim.warmup,
        reward=(sc.reward.zeta1, sc.reward.zeta2, sc.reward.power_unit),
        regret_per_device=sc.reward.regret_per_device,
        device_xy=world.device_xy,
        eps_on=world.eps_on,
        eps_off=world.eps_off,
        activation=world.activation,
        stationary_activity=world.stationary_activity,
        tau_s=world.tau_s,
        power_ref_w=world.power_ref_w,
    )


class Simulation:
    """One replication: a SimPy environment with every process of the model.

    Parameters
    ----------
    world : a built :class:`~desim_uav.world.World` (:func:`~desim_uav.world.build_world`); its seed is the
        run's master seed.
    policy : an object with the policy interface (:class:`desim_uav.policy.Policy`).
    predictor : a predictor object, or the name of one of :func:`~desim_uav.prediction.predictor_names`;
        None: the scenario's ``observation.predictor``.
    full : keep per-device arrays (needed for a trace file).
    progress : called with the number of finished slots every 1024 slots.
    """

    def __init__(
        self,
        world: World,
        policy: Policy,
        slots: int,
        *,
        predictor: Predictor | str | None = None,
        full: bool = False,
        progress: Callable[[int], None] | None = None,
    ):
        _built(world, policy)
        self.world = world
        sc = world.scenario
        self.slots = int(slots)
        too_long = record_error(self.slots, world.n_uavs)  # the record below is allocated up front
        if too_long:
            raise DesimError(f"slots: {too_long}")
        self.env = simpy.Environment()
        self.policy = policy
        self.progress = progress
        if predictor is None:
            predictor = sc.observation.predictor
        self.predictor = make_predictor(predictor) if isinstance(predictor, str) else predictor
        self.predictor.reset(world)
        policy.reset(seed=world.seed, context=policy_context(world))

        self.traffic = DeviceTraffic(world.activation, world.n_events, stream(world.seed, "traffic"))
        self.chains = [
            EventChain(
                self.env,
                k,
                world.eps_on[k],
                world.eps_off[k],
                stream(world.seed, "events", k),
                self.traffic.set_event,
                holding=sc.events.holding,
                holding_cv=sc.events.holding_cv,
            )
            for k in range(world.n_events)
        ]
        for ch in self.chains:
            self.traffic.set_event(ch.k, ch.state)
        costs = world.costs
        self.uavs = [
            Uav(
                self.env,
                u,
                tuple(world.start_cells[u]),
                world.cells,
                full=sc.uav.battery_quanta,
                fly_cost=costs.fly,
                max_service_cost=costs.max_service,
                charge_slots=sc.charging.duration_slots,
            )
            for u in range(world.n_uavs)
        ]
        self.record = RunRecord.allocate(
            self.slots, world.n_devices, world.n_uavs, world.n_events, full
        )
        self.record.meta.update(record_meta(world, policy, self.predictor))
        self.controller = Controller(self.env, SlotRules.of(sc), world, self.uavs, self.traffic, policy,
                                     self.predictor, self.record, progress)
        self._stepped = None

    def run(self) -> RunRecord:
        """Run every slot and return the record (with trip and conflict counts in ``meta``)."""
        done = self.env.process(self.controller.run(self.slots))
        self.env.run(until=done)
        return self._finish()

    # -- stepped mode: an external agent acts at each decision point ------------------------
    def start(self) -> Observation:
        """Begin a stepped run and advance to the first decision point; returns its observation.

        Then call :meth:`act` once per slot. The SimPy processes are the same
        as in :meth:`run`; only the controller waits for the agent each slot.
        """
        self._stepped = self.env.process(self.controller.run_stepped(self.slots))
        self._advance()
        return self.controller.observation

    @property
    def observation(self) -> Observation:
        """The current decision point's observation."""
        return self.controller.observation

    def act(self, action) -> tuple[float, float, int]:
        """Apply the (U, 2) ``action`` to the current slot and advance to the next decision point.

        Returns the slot's (mean AoI, mean power in W, regret R(t)).
        """
        self.controller.decide(action)
        self._advance()
        aoi_sum, power_sum, regret = self.controller.last_slot()
        d = self.world.n_devices
        return aoi_sum / d, power_sum / d, regret

    def last_slot_devices(self) -> tuple[list[int], list[int], list[float], list[int], int]:
        """The last slot's A_d(t) (after the update), the devices that delivered, their P_d in W, the
        devices scheduled, and the resources omega_t counts (U, or the scheduled devices without
        ``reward.idle_regret``)."""
        return self.controller.last_slot_devices()

    def activity(self) -> list[bool]:
        """The current slot's true activity W(t) (for drawing it; policies get it only when privileged)."""
        return self.controller.activity()

    @property
    def done(self) -> bool:
        """Whether a stepped run has finished its last slot."""
        return self._stepped is not None and self._stepped.triggered

    def _advance(self) -> None:
        env, ctl = self.env, self.controller
        while not ctl.awaiting and not self._stepped.triggered:
            env.step()
        if self._stepped.triggered:
            self._finish()

    def _finish(self) -> RunRecord:
        invalid, duplicates = self.controller.conflicts()
        self.record.meta.update(
            recharge_trips=[u.trips for u in self.uavs],
            trips_started=trips_started(self.record.arrays["mode"]).tolist(),
            invalid_moves=invalid,
            duplicate_picks=duplicates,
            event_toggles=[c.toggles for c in self.chains],
        )
        return self.record


def _built(world: Any, policy: Any) -> None:
    """The core runs built objects only: names and files are resolved above it (:mod:`analysis.resolve`)."""
    if not isinstance(world, World):
        raise DesimError(f"the simulation core takes a built World, not {type(world).__name__} {world!r:.60}; "
                         "use analysis.simulate for scenario names and files, or desim_uav.world.build_world")
    if isinstance(policy, str):
        raise DesimError(f"the simulation core takes a policy object, not the spec {policy!r}; "
                         "use analysis.simulate for specs such as 'greedy@fa'")


def simulate(
    world: World,
    policy: Policy,
    slots: int | None = None,
    *,
    predictor: Predictor | str | None = None,
    full: bool = False,
    progress: Callable[[int], None] | None = None,
) -> RunRecord:
    """Run ``policy`` on the built ``world`` for ``slots`` (default ``sim.slots``); the world's seed is the run's.

    ``predictor``: a predictor object or name, else the scenario's ``observation.predictor``. Scenario
    names, files and policy specs (``"greedy@fa"``, a run folder) go through :func:`analysis.simulate`.
    """
    _built(world, policy)
    n = world.scenario.sim.slots if slots is None else slots
    return Simulation(world, policy, n, predictor=predictor, full=full, progress=progress).run()
