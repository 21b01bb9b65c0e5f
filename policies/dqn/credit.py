"""How the U decisions of a slot become replay transitions (``DqnConfig.credit``).

``"step"`` (default, docs/MODEL.md L1): every UAV decision is one transition
<s, a, r, s'> of the sequential MDP; the slot's reward r(t) is paid on the
last UAV's step, earlier steps get 0 and bootstrap through the mid-slot state.

``"slot"`` (option, not in the paper): each UAV's transition spans a whole
slot, <s_u(t), a_u(t), r(t), s_u(t+1)>: the state UAV u saw when it decided,
its action, the slot's reward, and the state it sees at its next decision.
Every UAV is credited with r(t) at once, with the other UAVs' choices as part
of its environment (independent learners sharing one network); gamma then
discounts per slot. :class:`SlotCredit` holds each UAV's half-finished
transition until its next decision point; an episode end flushes them, so
checkpoints (taken at episode ends) never hold one.
"""

from __future__ import annotations

import numpy as np


class SlotCredit:
    def __init__(self, memory, n_devices: int, n_uavs: int, scale: float):
        self.memory = memory
        self.scale = scale
        self.turn_offset = 2 * n_devices + 4 * n_uavs  # the deciding-UAV one-hot (envs/features.py)
        self.pending: list[tuple | None] = [None] * n_uavs  # (s_u, a_u) of the running slot
        self.ready: list[tuple | None] = [None] * n_uavs  # (s_u, a_u, r) awaiting s_u(t + 1)

    def decision(self, obs: np.ndarray, mask: np.ndarray, uav: int) -> None:
        """UAV ``uav`` is about to decide in ``obs``: that is the next state of its last transition."""
        done = self.ready[uav]
        if done is not None:
            self.memory.add(done[0], done[1], done[2], obs, False, mask)
            self.ready[uav] = None

    def acted(self, obs: np.ndarray, action: int, uav: int) -> None:
        self.pending[uav] = (obs, action)

    def slot_done(self, reward: float) -> None:
        for u, p in enumerate(self.pending):
            if p is not None:
                self.ready[u] = (p[0], p[1], reward * self.scale)
                self.pending[u] = None

    def episode_end(self, final_obs: np.ndarray, masks) -> None:
        """Truncation: each UAV's last transition ends in the final state, seen as its turn."""
        for u, done in enumerate(self.ready):
            if done is None:
                continue
            nxt = final_obs.copy()
            nxt[self.turn_offset : self.turn_offset + len(self.ready)] = 0.0
            nxt[self.turn_offset + u] = 1.0
            self.memory.add(done[0], done[1], done[2], nxt, False, masks(u))
            self.ready[u] = None
        self.pending = [None] * len(self.pending)
