"""What both RL adapters share: a stepped :class:`~desim_uav.simulation.Simulation` and the reward."""

from __future__ import annotations

import numpy as np

from desim_uav.envs.features import (
    StateLayout,
    action_mask,
    encode_shared,
    moved_positions,
    with_turn,
)
from desim_uav.model.reward import (
    immediate_reward,
    power_in_reward_unit,
    regret_shares,
    regret_weight,
)
from desim_uav.scenario import Scenario
from desim_uav.simulation import Simulation
from desim_uav.world import build_world


class ExternalAgent:
    """Placeholder policy of a stepped simulation: the adapter supplies every action."""

    name = "external"
    privileged = False

    def reset(self, seed=None, context=None) -> None:
        return None

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        raise RuntimeError("a stepped simulation takes its actions from Simulation.act()")


class EnvView:
    """What a learner may read of an environment beside its observations, read-only: the state's
    layout, the devices' cells (a fixed world's), the scenario and predictor it runs, the current world and
    its decision-point observation."""

    def __init__(self, core: EnvCore) -> None:
        self._core = core
        self.scenario = core.scenario
        self.predictor: str = core.predictor
        self.layout: StateLayout = core.layout
        self.n_devices: int = core.n_devices
        self.device_cell: np.ndarray = core.device_cell.copy()
        self.device_cell.flags.writeable = False

    @property
    def world(self):
        """The current episode's :class:`~desim_uav.world.World` (None before the first reset)."""
        return None if self._core.sim is None else self._core.sim.world

    @property
    def observation(self):
        """The current slot's :class:`~desim_uav.observation.Observation` (the policies' view)."""
        return self._core.obs


class EnvCore:
    """One episode at a time of the SimPy model, driven slot by slot."""

    def __init__(self, scenario: Scenario, predictor: str | None, horizon: int | None, reward_parts: bool = False):
        if not isinstance(scenario, Scenario):
            raise TypeError(f"EnvCore takes a Scenario (load_scenario), not {type(scenario).__name__}")
        self.scenario = sc = scenario
        self.predictor = predictor or sc.observation.predictor
        self.horizon = int(horizon or sc.sim.slots)
        world = build_world(sc)
        self.n_devices, self.n_uavs = world.n_devices, world.n_uavs
        self.layout = StateLayout(world.n_devices, world.n_uavs)
        r = sc.reward
        self._regret_w = regret_weight(r.zeta2, r.regret_per_device, world.n_devices)
        self.device_cell = world.device_cell  # the layout of sim.fixed_world (per-device networks read it)
        self.sim: Simulation | None = None
        #: also return r(t)'s per-device terms (``info["reward_parts"]``; reward decomposition, policies/dqn)
        self.reward_parts_on = bool(reward_parts)
        self.obs = None
        self._shared_key = None
        self._shared = None

    def reset(self, seed: int) -> None:
        world = build_world(self.scenario, seed)
        self.sim = Simulation(world, ExternalAgent(), self.horizon, predictor=self.predictor)
        self.obs = self.sim.start()
        self._world, self._served = world, None
        self._ref_w = world.power_ref_w

    @property
    def done(self) -> bool:
        return self.sim is not None and self.sim.done

    @property
    def slot(self) -> int:
        return 0 if self.obs is None else int(self.obs.t) + (1 if self.done else 0)

    def act(self, actions) -> tuple[float, dict[str, float]]:
        """Apply one slot's (U, 2) actions; returns r(t) of eq. (reward_function) and its parts."""
        actions = np.asarray(actions, dtype=np.int64).reshape(self.n_uavs, 2)
        self._served = actions[:, 0].copy()
        mean_age, mean_power_w, regret = self.sim.act(actions)
        r = self.scenario.reward
        p = power_in_reward_unit(mean_power_w, r.power_unit, self._ref_w)
        reward = immediate_reward(mean_age, p, regret, r.zeta1, self._regret_w)
        info = {"mean_aoi": mean_age, "mean_power_w": mean_power_w, "regret": regret}
        if self.reward_parts_on:
            info["reward_parts"] = self.reward_parts(regret)
        return reward, info

    def reward_parts(self, regret: int) -> np.ndarray:
        """r(t) split into D + 1 terms that sum to it (eq. (reward_function); docs/MODEL.md#reward-decomposition): for
        each device d, -(A_d(t) + zeta1 P_d(t)) / D (P_d in the reward's power unit, 0 if d did not
        send) minus the weighted share of R(t) its own resource carries if it was scheduled and silent;
        last, the idle resources' share (``model.reward.regret_shares``)."""
        r = self.scenario.reward
        aoi, delivered, powers, taken, resources = self.sim.last_slot_devices()
        d = self.n_devices
        parts = np.zeros(d + 1)
        parts[:d] = aoi
        if delivered:
            parts[delivered] += r.zeta1 * power_in_reward_unit(np.asarray(powers), r.power_unit, self._ref_w)
        parts[:d] /= -d
        silent, share, idle = regret_shares(regret, taken, delivered, resources)
        if silent:
            parts[silent] -= self._regret_w * share
        parts[d] = -self._regret_w * idle
        return parts

    def encode(self, turn: int | None, taken, moves=()) -> np.ndarray:
        """The state for UAV ``turn`` (None: the global view); the slot's shared part is cached.

        ``taken`` and ``moves``: the devices and the moves UAVs 0..turn-1 chose this slot; the
        state shows those UAVs at their post-move cells (features.py, docs/MODEL.md#action-space).
        """
        key = (id(self.sim), self.obs.t, self.done)
        if self._shared_key != key:
            sc = self.scenario
            self._shared = encode_shared(self.obs, sc.aoi.a_max, sc.grid.cells, sc.uav.battery_quanta)
            self._shared_key = key
        pos = moved_positions(self.obs, moves, self.scenario.grid.cells)
        return with_turn(self._shared, self.layout, turn, taken, pos)

    def frame(self) -> np.ndarray:
        """The current slot as an RGB array (:func:`desim_uav.envs.render.render_grid`): the UAVs where
        the slot finds them, the devices active in it, lines to the devices the last slot scheduled, and
        under the grid the slot and the mean AoI."""
        from desim_uav.envs.render import render_grid, with_caption

        if self.sim is None:
            raise RuntimeError("call reset() before render()")
        w = self._world
        active = None if self.done else self.sim.activity()
        img = render_grid(w.cells, w.device_cell, w.depots, self.obs.uav_cell, self.obs.away, active, self._served)
        return with_caption(img, int(self.obs.t), float(np.mean(self.obs.aoi)))

    def mask(self, turn: int, taken) -> np.ndarray:
        return action_mask(self.obs, min(turn, self.n_uavs - 1), taken, self.n_devices)
