"""The replay memory of Sec. V-C: a ring buffer of <s, a, r, s', discount, mask(s')> in torch tensors.

``discount`` is what multiplies the bootstrap of the transition's TD target
(``policies/dqn/update.py``): gamma on the step that completes a slot, 1 on the
steps between the UAVs of a slot, 0 after a termination (the environment never
terminates; a truncated episode bootstraps like any other step).

Tensors (not numpy arrays) so that a checkpoint holding the buffer loads
with ``torch.load(weights_only=True)``.

With ``keep = k > 0`` (demonstrations, ``policies/dqn/demo.py``) the buffer
also stores each transition's expert action (-1: none), the first k
transitions are never overwritten (the ring wraps to k, not 0: DQfD keeps its
demonstrations for the whole run), and :meth:`ReplayBuffer.sample` returns the
expert actions as a seventh tensor.

With ``n_parts = C > 0`` (reward decomposition, ``network.decompose``) each
transition also stores the C terms its reward is the sum of, and
:meth:`ReplayBuffer.sample` returns them as its last tensor, (B, C).

With ``group = U > 1`` (value decomposition, ``learner = "vdn"``) transitions come in slots of U
consecutive rows, one per UAV (the capacity is a multiple of U), and :meth:`ReplayBuffer.sample` draws
whole slots: ``batch_size // U`` of them (at least one), their rows in order.
"""

from __future__ import annotations

import numpy as np
import torch


class ReplayBuffer:
    def __init__(self, capacity: int, n_inputs: int, n_actions: int, keep: int = 0, n_parts: int = 0,
                 group: int = 1):
        if not 0 <= keep < capacity:
            raise ValueError(f"keep must be in [0, capacity), got {keep} for capacity {capacity}")
        if group > 1 and (keep or capacity % group):
            raise ValueError(f"slots of {group} rows need a capacity that is a multiple of {group} and keep = 0")
        self.capacity, self.keep, self.group = capacity, keep, group
        self.obs = torch.zeros((capacity, n_inputs), dtype=torch.float32)
        self.next_obs = torch.zeros((capacity, n_inputs), dtype=torch.float32)
        self.actions = torch.zeros(capacity, dtype=torch.int64)
        self.rewards = torch.zeros(capacity, dtype=torch.float32)
        self.discounts = torch.zeros(capacity, dtype=torch.float32)
        self.next_masks = torch.zeros((capacity, n_actions), dtype=torch.bool)
        self._keys = ("obs", "next_obs", "actions", "rewards", "discounts", "next_masks")
        if keep:
            self.experts = torch.full((capacity,), -1, dtype=torch.int64)
            self._keys += ("experts",)
        self.n_parts = n_parts
        if n_parts:
            self.parts = torch.zeros((capacity, n_parts), dtype=torch.float32)
            self._keys += ("parts",)
        self.pos = 0
        self.size = 0
        # numpy views of the same memory: cheap single-row writes
        self._np = {k: getattr(self, k).numpy() for k in self._keys}

    def add(self, obs, action: int, reward: float, next_obs, discount: float, next_mask, expert: int = -1,
            parts=None) -> None:
        i, v = self.pos, self._np
        if self.keep:
            v["experts"][i] = expert
        if self.n_parts:
            v["parts"][i] = 0.0 if parts is None else parts
        v["obs"][i] = obs
        v["next_obs"][i] = next_obs
        v["actions"][i] = action
        v["rewards"][i] = reward
        v["discounts"][i] = discount
        v["next_masks"][i] = next_mask
        self.pos = i + 1 if i + 1 < self.capacity else self.keep
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> tuple[torch.Tensor, ...]:
        if self.group > 1:
            g = self.group
            starts = rng.integers(0, self.size // g, size=max(1, batch_size // g)) * g
            idx = torch.from_numpy((starts[:, None] + np.arange(g)).ravel())
        else:
            idx = torch.from_numpy(rng.integers(0, self.size, size=batch_size))
        batch = (self.obs[idx], self.actions[idx], self.rewards[idx], self.next_obs[idx], self.discounts[idx], self.next_masks[idx])
        if self.keep:
            batch += (self.experts[idx],)
        return batch + (self.parts[idx],) if self.n_parts else batch

    def state_dict(self) -> dict:
        n = self.size
        d = {key: getattr(self, key)[:n].clone() for key in self._keys}
        return {**d, "pos": self.pos, "size": self.size}

    def load_state_dict(self, d: dict) -> None:
        n = int(d["size"])
        for key in self._keys:
            getattr(self, key)[:n] = d[key][:n]
        self.pos, self.size = int(d["pos"]), n
