"""Gymnasium adapter: ``gymnasium.make("desim_uav/UavAoI-v0", scenario="paper")``.

One environment step is one UAV's decision; a slot of the SimPy model
advances once every UAV has decided (see :mod:`desim_uav.envs.features`),
so an episode of ``horizon`` slots is U x horizon steps (what
``gymnasium.wrappers.RecordEpisodeStatistics`` reports as its length ``l``);
the state of UAV u > 0 shows the devices UAVs 0..u-1 took and the cells
their moves take them to.

The action space is ``Discrete(5 (D + 1))``: action a = 5 (d + 1) + m picks
device d (d = -1: nobody, a = 0..4) and move m (0 hover, 1 north, 2 south,
3 east, 4 west); :func:`~desim_uav.envs.features.encode_action` and
:func:`~desim_uav.envs.features.decode` convert. ``info["action_mask"]``
marks the valid ones (a device another UAV took this slot, or a move off the
grid or while away, is invalid; an invalid action falls under the scenario's
conflict rules).
The slot's reward r(t) of eq. (reward_function) is paid on the step that
completes the slot, 0 on the others. Episodes are truncated after
``horizon`` slots and never terminate: recharging trips are part of the
dynamics, not the end of an episode.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from desim_uav.envs.core import EnvCore, EnvView
from desim_uav.envs.features import StateLayout, decode, n_actions
from desim_uav.envs.render import RENDER_MODES, Window, check_render_mode
from desim_uav.scenario import load_scenario


class UavAoIEnv(gym.Env):
    """The paper's MDP as a single-agent Gymnasium environment.

    Parameters
    ----------
    scenario : preset name, TOML path, dict or Scenario.
    predictor : traffic predictor name for the state's activity (default: the
        scenario's ``observation.predictor``): ``fa``, ``bayes``, ``lstm``,
        ``genie`` or ``stationary``.
    horizon : slots per episode (default ``sim.slots``).
    reward_parts : also give r(t)'s D + 1 terms (they sum to it) as ``info["reward_parts"]`` on the
        step that completes a slot (reward decomposition; :meth:`desim_uav.envs.core.EnvCore.reward_parts`).
    render_mode : None; ``"rgb_array"``: :meth:`render` returns the grid, UAVs, devices
        (active ones marked) and depots, with the slot and mean AoI under them, as an (H, W, 3)
        uint8 array (:mod:`desim_uav.envs.render`), so ``gymnasium.wrappers.RecordVideo`` works
        (it needs ``pip install moviepy``); ``"human"``: the same frames in a matplotlib window,
        updated at reset and at every slot (:meth:`render` returns None).

    ``info["action_mask"]`` (and :meth:`action_masks`) give the valid actions; :attr:`view` is what a
    learner may read beside the observations (:class:`~desim_uav.envs.core.EnvView`).
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 4}

    def __init__(self, scenario: Any = "paper", predictor: str | None = None, horizon: int | None = None,
                 render_mode: str | None = None, reward_parts: bool = False):
        self.render_mode = check_render_mode(render_mode)
        self._window = Window(self.metadata["render_fps"]) if self.render_mode == "human" else None
        self.core = EnvCore(load_scenario(scenario), predictor, horizon, reward_parts)
        self.view = EnvView(self.core)
        d, u = self.core.n_devices, self.core.n_uavs
        self.action_space = spaces.Discrete(n_actions(d))
        self.observation_space = spaces.Box(0.0, 1.0, shape=(StateLayout(d, u).size,), dtype=np.float32)
        self._turn = 0
        self._actions: list[list[int]] = []
        self._taken: list[int] = []

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.core.reset(int(self.np_random.integers(0, 2**31 - 1)))
        self._new_slot()
        if self._window is not None:
            self._window.show(self.core.frame())
        return self._observe(), self._info()

    def step(self, action):
        if self.core.sim is None:
            raise RuntimeError("call reset() before step()")
        dev, mv = decode(action)
        self._actions.append([dev, mv])
        if dev >= 0:
            self._taken.append(dev)
        self._turn += 1
        reward, parts = 0.0, None
        if self._turn == self.core.n_uavs:
            reward, parts = self.core.act(self._actions)
            self._new_slot()
            if self._window is not None:
                self._window.show(self.core.frame())
        info = self._info()
        if parts is not None:
            info.update(parts)
        return self._observe(), float(reward), False, self.core.done, info

    def render(self):
        """The current slot as an RGB array with ``render_mode="rgb_array"``; None otherwise (``"human"``
        draws at reset and at every slot)."""
        return self.core.frame() if self.render_mode == "rgb_array" else None

    def close(self):
        if self._window is not None:
            self._window.close()

    def action_masks(self) -> np.ndarray:
        return self.core.mask(self._turn, self._taken)

    def _new_slot(self) -> None:
        self._turn = 0
        self._actions = []
        self._taken = []

    def _observe(self) -> np.ndarray:
        # the UAVs that already decided in this slot are shown at their post-move cells (features.py)
        return self.core.encode(self._turn if not self.core.done else 0, self._taken, [mv for _, mv in self._actions])

    def _info(self) -> dict:
        return {"action_mask": self.action_masks(), "slot": self.core.slot, "uav": self._turn}
