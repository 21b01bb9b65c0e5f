"""A policy that acts like an agent of the Gymnasium environment: one state vector per UAV decision.

The simulator asks for a whole slot's (U, 2) action at once; an agent trained
on ``desim_uav/UavAoI-v0`` decides for one UAV at a time. This base class
rebuilds, for UAV u, the state the environment would show it (UAVs 0..u-1 at
their post-move cells and their devices taken, :mod:`desim_uav.envs.features`)
and asks :meth:`choose` for that UAV's discrete action. The trained DQN
(:class:`policies.dqn.agent.DqnPolicy`) and a Stable-Baselines3 model
(:class:`policies.sb3.Sb3Policy`) are two such policies.
"""

from __future__ import annotations

import numpy as np

from desim_uav.envs.features import (
    StateLayout,
    action_mask,
    decode,
    encode_shared,
    moved_positions,
    with_turn,
)
from desim_uav.errors import DesimError
from desim_uav.observation import Observation, PolicyContext
from policies.base import Policy


class StatePolicy(Policy):
    #: the state size the agent was trained for (None: any)
    n_inputs: int | None = None

    def choose(self, x: np.ndarray, invalid: np.ndarray) -> int:
        """The discrete action (:func:`desim_uav.envs.features.decode`) for state ``x``; ``invalid``
        marks the actions the environment's mask forbids."""
        raise NotImplementedError

    def _reset(self, context: PolicyContext) -> None:
        sc = context.scenario
        self._layout = StateLayout(context.n_devices, context.n_uavs)
        if self.n_inputs is not None and self._layout.size != self.n_inputs:
            raise DesimError(
                f"{self.name} was trained for a state of {self.n_inputs} inputs, but this scenario "
                f"(D={context.n_devices}, U={context.n_uavs}) has {self._layout.size}; use the scenario it was trained on"
            )
        self._enc = (sc.aoi.a_max, sc.grid.cells, sc.uav.battery_quanta)
        self._D, self._U = context.n_devices, context.n_uavs

    def _predict(self, obs: Observation, deterministic: bool) -> np.ndarray:
        taken: list[int] = []
        moves: list[int] = []
        rows = []
        shared = encode_shared(obs, *self._enc)
        for u in range(self._U):
            # as the Gymnasium env builds it: earlier UAVs at their post-move cells, their devices taken
            x = with_turn(shared, self._layout, u, taken, moved_positions(obs, moves, self._enc[1]))
            dev, mv = decode(self.choose(x, action_mask(obs, u, taken, self._D) == 0))
            rows.append((dev, mv))
            moves.append(mv)
            if dev >= 0:
                taken.append(dev)
        return np.array(rows, dtype=np.int64)
