"""PettingZoo adapter: one agent per UAV, all acting in the same slot."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from desim_uav.envs.core import EnvCore, EnvView
from desim_uav.envs.features import StateLayout, decode, local_view, n_actions
from desim_uav.envs.render import RENDER_MODES, Window, check_render_mode
from desim_uav.scenario import load_scenario


class UavAoIParallelEnv(ParallelEnv):
    """The paper's MDP as a cooperative multi-agent environment.

    Agents ``uav_0 .. uav_{U-1}`` act simultaneously each slot; every agent
    receives the team reward r(t) of eq. (reward_function). Agent u observes
    the global state with its own one-hot in the 'deciding UAV' block (all
    agents decide at once, so no agent sees another's device or move of the
    slot: 'taken' is empty and the positions are the slot's start);
    :meth:`state` is the global view (no one-hot). If two agents pick the same
    device, the scenario's conflict rule applies (``first_wins``: the
    lower-index UAV serves). Truncated after ``horizon`` slots.

    With ``observation.view = "local"`` an agent's observation withholds the other UAVs' Delta and away
    entries (0; :func:`~desim_uav.envs.features.local_view`). ``reward_parts`` also gives r(t)'s D + 1 terms
    as ``infos[agent]["reward_parts"]`` (reward decomposition), and :attr:`view` is what a learner may read
    beside the observations, as in the Gymnasium env.
    """

    metadata = {"name": "desim_uav_parallel_v0", "render_modes": RENDER_MODES, "render_fps": 4}

    def __init__(self, scenario: Any = "paper", predictor: str | None = None, horizon: int | None = None,
                 render_mode: str | None = None, reward_parts: bool = False):
        self.render_mode = check_render_mode(render_mode)
        self._window = Window(self.metadata["render_fps"]) if self.render_mode == "human" else None
        self.core = EnvCore(load_scenario(scenario), predictor, horizon, reward_parts)
        self.view = EnvView(self.core)
        self._local = self.core.scenario.observation.view == "local"
        d, u = self.core.n_devices, self.core.n_uavs
        self.possible_agents = [f"uav_{i}" for i in range(u)]
        self.agents: list[str] = []
        # one space object per agent, returned every time, as PettingZoo asks
        self.observation_spaces = {
            a: spaces.Box(0.0, 1.0, shape=(StateLayout(d, u).size,), dtype=np.float32) for a in self.possible_agents
        }
        self.action_spaces = {a: spaces.Discrete(n_actions(d)) for a in self.possible_agents}
        self.state_space = spaces.Box(0.0, 1.0, shape=(StateLayout(d, u).size,), dtype=np.float32)
        self._rng = np.random.default_rng()

    def render(self):
        """The current slot as an RGB array with ``render_mode="rgb_array"``; None otherwise (``"human"``
        draws at reset and at every slot), as the Gymnasium env."""
        return self.core.frame() if self.render_mode == "rgb_array" else None

    def close(self):
        if self._window is not None:
            self._window.close()

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self.core.reset(int(self._rng.integers(0, 2**31 - 1)))
        self.agents = self.possible_agents[:]
        if self._window is not None:
            self._window.show(self.core.frame())
        return self._observations(), self._infos()

    def step(self, actions: dict[str, int]):
        joint = [list(decode(actions[a])) if a in actions else [-1, 0] for a in self.possible_agents]
        reward, parts = self.core.act(joint)
        done = self.core.done
        if self._window is not None:
            self._window.show(self.core.frame())
        obs = self._observations()
        rewards = {a: float(reward) for a in self.agents}
        terminations = {a: False for a in self.agents}
        truncations = {a: done for a in self.agents}
        infos = self._infos()
        for a in self.agents:
            infos[a].update(parts)
        if done:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        return self.core.encode(None, ())

    @property
    def np_random(self) -> np.random.Generator:
        """The generator that draws each episode's seed (set by ``reset(seed=...)``), as Gymnasium's."""
        return self._rng

    def _observations(self) -> dict[str, np.ndarray]:
        core, lay = self.core, self.core.layout
        out = {a: core.encode(i, ()) for i, a in enumerate(self.possible_agents) if a in self.agents}
        if self._local:
            for i, a in enumerate(self.possible_agents):
                if a in out:
                    local_view(out[a], lay, i)
        return out

    def _infos(self) -> dict[str, dict]:
        return {
            a: {"action_mask": self.core.mask(i, ()), "slot": self.core.slot}
            for i, a in enumerate(self.possible_agents)
            if a in self.agents
        }


def parallel_env(**kwargs: Any) -> UavAoIParallelEnv:
    """PettingZoo's factory of the parallel API (the keywords of :class:`UavAoIParallelEnv`)."""
    return UavAoIParallelEnv(**kwargs)


def raw_env(**kwargs: Any):
    """The AEC form (PettingZoo's ``raw_env``): the UAVs act in turn, ``uav_0`` first, and the slot advances
    once all have acted; each agent still sees the slot's start, as in the parallel env."""
    from pettingzoo.utils.conversions import parallel_to_aec_wrapper

    return parallel_to_aec_wrapper(UavAoIParallelEnv(**kwargs))


def env(**kwargs: Any):
    """The AEC form with PettingZoo's order checks (``env()``, as PettingZoo's own environments give it)."""
    from pettingzoo.utils.wrappers import OrderEnforcingWrapper

    return OrderEnforcingWrapper(raw_env(**kwargs))
