"""A policy that acts like an agent of the Gymnasium environment: one state vector per UAV decision.

The simulator asks for a whole slot's (U, 2) action at once; an agent trained
on ``desim_uav/UavAoI-v0`` decides for one UAV at a time. This base class
rebuilds, for UAV u, the state the environment would show it (UAVs 0..u-1 at
their post-move cells and their devices taken, :mod:`desim_uav.envs.features`)
and asks :meth:`choose` for that UAV's discrete action. The trained DQN
(:class:`policies.dqn.agent.DqnPolicy`) and a Stable-Baselines3 model
(:class:`policies.sb3.Sb3Policy`) are two such policies.

A policy with ``simultaneous = True`` (the decentralised learners, ``learner = "independent" | "vdn"``)
decides as the decentralised learners' agents do instead (:class:`policies.dqn.team.TeamEnv`): every UAV from
the slot's start, with its own one-hot, leaving the devices the claims give another UAV to it (their ``taken`` entries set,
their actions masked: :class:`~desim_uav.envs.features.Claims`, docs/MODEL.md#claims), in
``observation.view = "local"`` its own view (:func:`~desim_uav.envs.features.local_view`), all of a slot's UAVs
in one :meth:`choose_batch`.
"""

from __future__ import annotations

import numpy as np

from desim_uav.envs.features import (
    Claims,
    StateLayout,
    action_mask,
    decode,
    encode_shared,
    local_view,
    moved_positions,
    team_masks,
    with_turn,
)
from desim_uav.errors import DesimError
from desim_uav.observation import Observation, PolicyContext
from policies.base import Policy


class StatePolicy(Policy):
    #: the state size the agent was trained for (None: any)
    n_inputs: int | None = None
    #: every UAV decides from the slot's start, as the parallel env's agents (the module docstring)
    simultaneous: bool = False
    #: the ``observation.view`` the agent was trained with (None: the scenario's it runs on)
    view: str | None = None

    def choose(self, x: np.ndarray, invalid: np.ndarray) -> int:
        """The discrete action (:func:`desim_uav.envs.features.decode`) for state ``x``; ``invalid``
        marks the actions the environment's mask forbids."""
        raise NotImplementedError

    def choose_batch(self, xs: np.ndarray, invalid: np.ndarray) -> np.ndarray:
        """:meth:`choose` for a batch of states (B, n) and masks (B, n_actions); a subclass that scores a
        batch in one call overrides it (the DQN: one forward pass)."""
        return np.array([self.choose(x, inv) for x, inv in zip(xs, invalid, strict=True)], dtype=np.int64)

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
        self._local = (self.view or sc.observation.view) == "local"
        claims = getattr(self, "_claims", None)  # kept from run to run on the same layout, with what it worked out
        if claims is None or not claims.serves(context.device_cell, context.cells):
            self._claims = Claims(context.device_cell, context.cells)
        self._ids = np.arange(self._U)

    def _predict(self, obs: Observation, deterministic: bool) -> np.ndarray:
        if self.simultaneous:
            return self._decide([obs], self.choose_batch)[0]
        return self._decide([obs], lambda xs, invalid: [self.choose(xs[0], invalid[0])])[0]

    def predict_batch(self, observations: list[Observation]) -> list[np.ndarray]:
        """The (U, 2) actions of several runs' current slots, one :meth:`choose_batch` per UAV turn
        (:func:`desim_uav.lockstep.simulate_many`); each equal to :meth:`predict` of its observation."""
        if not self.privileged:
            observations = [o.without_truth() if o.active is not None else o for o in observations]
        return self._decide(observations, self.choose_batch)

    def _decide(self, observations: list[Observation], choose) -> list[np.ndarray]:
        if self.simultaneous:
            return self._decide_together(observations, choose)
        n, cells = len(observations), self._enc[1]
        taken: list[list[int]] = [[] for _ in range(n)]
        moves: list[list[int]] = [[] for _ in range(n)]
        rows = np.empty((n, self._U, 2), dtype=np.int64)
        shared = [encode_shared(obs, *self._enc) for obs in observations]
        for u in range(self._U):
            # as the Gymnasium env builds it: earlier UAVs at their post-move cells, their devices taken
            xs = np.stack([with_turn(shared[i], self._layout, u, taken[i], moved_positions(obs, moves[i], cells))
                           for i, obs in enumerate(observations)])
            invalid = np.stack([action_mask(obs, u, taken[i], self._D) == 0 for i, obs in enumerate(observations)])
            for i, a in enumerate(choose(xs, invalid)):
                dev, mv = decode(int(a))
                rows[i, u] = dev, mv
                moves[i].append(mv)
                if dev >= 0:
                    taken[i].append(dev)
        return list(rows)

    def _decide_together(self, observations: list[Observation], choose) -> list[np.ndarray]:
        """Every run's every UAV from the slot's start, in one :meth:`choose_batch` (n x U states)."""
        u_all, lay = self._U, self._layout
        xs, masks = [], []
        for obs in observations:
            shared = encode_shared(obs, *self._enc)
            states = np.repeat(shared[None], u_all, 0)
            states[self._ids, lay.turn.start + self._ids] = 1.0  # each UAV's one-hot (with_turn, for all at once)
            mask = team_masks(obs, self._D)
            self._claims.leave(states, mask, lay, obs.tolist("uav_cell"))
            if self._local:
                for u in range(u_all):
                    local_view(states[u], lay, u)
            xs.append(states)
            masks.append(mask)
        if len(xs) == 1:  # one run: its states as they are
            xs, masks = xs[0], masks[0]
        else:
            xs, masks = np.concatenate(xs), np.concatenate(masks)
        picks = np.asarray(choose(xs, masks == 0), dtype=np.int64)
        rows = np.empty((len(observations), u_all, 2), dtype=np.int64)  # decode, for every UAV at once
        flat = rows.reshape(-1, 2)
        np.divmod(picks, 5, out=(flat[:, 0], flat[:, 1]))
        flat[:, 0] -= 1
        return list(rows)
