"""The decentralised learners: every UAV its own agent, all acting at once (``learner = "independent" | "vdn"``).

The central learner of the paper (:class:`policies.dqn.train.Run`) decides for the UAVs one after
another, each seeing the earlier ones' choices. Here every UAV decides at the slot's start on the
PettingZoo parallel env (:class:`desim_uav.envs.pz_env.UavAoIParallelEnv`), seeing the state with its own
one-hot (``observation.view = "local"``: its own view). By one convention that every UAV computes from what all
of them see (the UAVs' cells, the predicted activity), each device belongs to one UAV: its nearest, unless a UAV
with no likely-active device takes it over (docs/MODEL.md#claims). Each UAV sees the others' devices as taken
and may not schedule them, so no two UAVs pick the same device. Both learners share one network across the UAVs
(parameter sharing; the one-hot is the UAV's id) and train on the team reward r(t):

* ``independent``: each UAV's transition (s_u, a_u, r, s'_u) is a transition of its own, discounted by
  gamma (every one spans a slot); the TD loss is the central learner's.
* ``vdn``: value decomposition (Sunehag et al., 2018). A slot's U transitions are stored and sampled
  together; the team's Q(s, a) = sum_u Q(s_u, a_u) is trained on r + gamma sum_u max_a' Q(s'_u, a')
  (``policies.dqn.update``, ``group = U``), and each UAV acts on its own Q.

One environment step is a slot, counted as U steps (one per UAV decision, as the central learner counts),
each with its turn at :meth:`Run.learn` (up to ``total_timesteps``); a batch holds ``update.batch_size`` rows
(VDN: ``batch_size // U`` slots of U rows), so a gradient step costs the same. Everything else (networks, replay, exploration,
held-out selection, checkpoints, resume) is the central learner's: :class:`policies.dqn.train.Run` takes
its environment (:class:`TeamEnv`), acting (:func:`act`) and replay writes (:func:`remember`) from here.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from desim_uav.envs.features import Claims
from desim_uav.envs.pz_env import UavAoIParallelEnv


class TeamEnv:
    """The parallel env as the trainer steps it: states (U, n), masks (U, n_actions), one team reward; each UAV
    leaves the devices the claims give another UAV to it (:class:`~desim_uav.envs.features.Claims`)."""

    def __init__(self, scenario, predictor: str, horizon: int, reward_parts: bool):
        self.pz = UavAoIParallelEnv(scenario=scenario, predictor=predictor, horizon=horizon, reward_parts=reward_parts)
        self.agents = list(self.pz.possible_agents)
        self.n_uavs = len(self.agents)
        self.view = self.pz.view
        self.observation_space: spaces.Box = self.pz.observation_spaces[self.agents[0]]
        self.action_space: spaces.Discrete = self.pz.action_spaces[self.agents[0]]
        self._claims = Claims(self.view.device_cell, self.view.scenario.grid.cells)

    @property
    def np_random(self) -> np.random.Generator:
        return self.pz.np_random

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict]:
        obs, infos = self.pz.reset(seed=seed)
        states, masks = self._claimed(obs, infos)
        return states, {"action_mask": masks}

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        obs, rewards, terms, truncs, infos = self.pz.step({a: int(x) for a, x in zip(self.agents, actions, strict=True)})
        first = self.agents[0]
        info = {k: v for k, v in infos[first].items() if k not in ("action_mask", "slot")}
        states, info["action_mask"] = self._claimed(obs, infos)
        return states, rewards[first], terms[first], truncs[first], info

    def _claimed(self, obs: dict, infos: dict) -> tuple[np.ndarray, np.ndarray]:
        states = np.stack([obs[a] for a in self.agents])
        masks = np.stack([infos[a]["action_mask"] for a in self.agents])
        cells = self.view.observation.tolist("uav_cell")
        self._claims.leave(states, masks, self.view.layout, cells)
        return states, masks


def act(run, obs: np.ndarray, info: dict) -> np.ndarray:
    """Every UAV's action for :meth:`Run.act <policies.dqn.train.Run.act>`: a random valid one with probability
    epsilon each (the run's generator, UAV by UAV), else its greedy one; the greedy UAVs share one forward pass."""
    masks = info["action_mask"]
    actions = np.empty(run.decisions, dtype=np.int64)
    greedy = []
    for u in range(run.decisions):
        if run.rng.random() < run.epsilon:
            actions[u] = run.uniform(masks[u])
        else:
            greedy.append(u)
    if greedy:
        q = run.q_forward(obs[greedy])
        q[masks[greedy] == 0] = -np.inf
        actions[greedy] = q.argmax(1)
    return actions


def remember(run, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray, terminated: bool,
             next_info: dict) -> None:
    """Save each UAV's transition of the slot for :meth:`Run.store <policies.dqn.train.Run.store>`, on the team
    reward, discounted by gamma (0 after a termination); VDN samples a slot's U rows together."""
    u = run.cfg.update
    discount = 0.0 if terminated else u.gamma
    parts = next_info["reward_parts"] if run.n_parts else None
    masks = next_info["action_mask"]
    for k in range(run.decisions):
        learn_r, p = reward, parts
        for cb in run.callbacks:  # what the learner sees (shaping)
            learn_r, p = cb.learner_reward(learn_r, p, obs[k], next_obs[k], discount)
        run.memory.add(obs[k], int(action[k]), learn_r * u.reward_scale, next_obs[k], discount, masks[k], -1,
                       None if p is None else p * u.reward_scale)
