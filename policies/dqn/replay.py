"""The replay memory of Sec. V-C: a ring buffer of <s, a, r, s', done, mask(s')> in torch tensors.

Tensors (not numpy arrays) so that a checkpoint holding the buffer loads
with ``torch.load(weights_only=True)``.
"""

from __future__ import annotations

import numpy as np
import torch


class ReplayBuffer:
    def __init__(self, capacity: int, n_inputs: int, n_actions: int):
        self.capacity = capacity
        self.obs = torch.zeros((capacity, n_inputs), dtype=torch.float32)
        self.next_obs = torch.zeros((capacity, n_inputs), dtype=torch.float32)
        self.actions = torch.zeros(capacity, dtype=torch.int64)
        self.rewards = torch.zeros(capacity, dtype=torch.float32)
        self.dones = torch.zeros(capacity, dtype=torch.float32)
        self.next_masks = torch.zeros((capacity, n_actions), dtype=torch.bool)
        self.pos = 0
        self.size = 0
        # numpy views of the same memory: cheap single-row writes
        self._np = {k: getattr(self, k).numpy() for k in ("obs", "next_obs", "actions", "rewards", "dones", "next_masks")}

    def add(self, obs, action: int, reward: float, next_obs, done: bool, next_mask) -> None:
        i, v = self.pos, self._np
        v["obs"][i] = obs
        v["next_obs"][i] = next_obs
        v["actions"][i] = action
        v["rewards"][i] = reward
        v["dones"][i] = done
        v["next_masks"][i] = next_mask
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> tuple[torch.Tensor, ...]:
        idx = torch.from_numpy(rng.integers(0, self.size, size=batch_size))
        return (self.obs[idx], self.actions[idx], self.rewards[idx], self.next_obs[idx], self.dones[idx], self.next_masks[idx])

    def state_dict(self) -> dict:
        n = self.size
        return {
            "obs": self.obs[:n].clone() if n < self.capacity else self.obs.clone(),
            "next_obs": self.next_obs[:n].clone() if n < self.capacity else self.next_obs.clone(),
            "actions": self.actions[:n].clone(),
            "rewards": self.rewards[:n].clone(),
            "dones": self.dones[:n].clone(),
            "next_masks": self.next_masks[:n].clone(),
            "pos": self.pos,
            "size": self.size,
        }

    def load_state_dict(self, d: dict) -> None:
        n = int(d["size"])
        for key in ("obs", "next_obs", "actions", "rewards", "dones", "next_masks"):
            getattr(self, key)[:n] = d[key][:n]
        self.pos, self.size = int(d["pos"]), n
