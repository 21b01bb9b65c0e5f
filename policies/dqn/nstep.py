"""n-step returns for the replay memory (``DqnConfig.n_step``; not in the paper, default 1).

With n > 1 a stored transition spans up to n environment steps:

    <s_t, a_t, R = sum_{i<k} gamma^i r_{t+i}, s_{t+k}>,   k = n, or fewer at an episode's end,

and its TD target is y = R + gamma^k max_a' Q(s_{t+k}, a' | theta_2) (Sutton & Barto, Sec. 7.1;
Rainbow's multi-step targets). The TD step (``update.py``) computes y = r + gamma (1 - done) max Q,
so the memory's ``done`` column carries 1 - gamma^(k-1) for a bootstrapped k-step transition (1 at
a true termination): gamma (1 - done) is then gamma^k. With n = 1 every transition is
<s, a, r, s', done> exactly as without this class.

Episodes here are truncated, never terminated (envs/gym_env.py), so the last transitions of an
episode bootstrap from its final state; :meth:`NStep.flush` writes them at the episode end, before
any checkpoint, so a checkpoint never holds a half-filled window.
"""

from __future__ import annotations

from collections import deque


class NStep:
    def __init__(self, memory, n: int, gamma: float):
        self.memory, self.n, self.gamma = memory, int(n), float(gamma)
        self.window: deque = deque()

    def add(self, obs, action: int, reward: float, next_obs, terminated: bool, next_mask) -> None:
        """One environment step (reward already scaled)."""
        self.window.append((obs, action, reward))
        if terminated:
            self.flush(next_obs, next_mask, terminal=True)
        elif len(self.window) == self.n:
            self._emit(next_obs, next_mask, terminal=False)

    def flush(self, next_obs, next_mask, terminal: bool = False) -> None:
        """Write every pending transition, each bootstrapping from ``next_obs`` (or not, if terminal)."""
        while self.window:
            self._emit(next_obs, next_mask, terminal)

    def _emit(self, next_obs, next_mask, terminal: bool) -> None:
        k = len(self.window)
        ret, g = 0.0, 1.0
        for _, _, r in self.window:
            ret += g * r
            g *= self.gamma
        obs, action, _ = self.window.popleft()
        done = 1.0 if terminal else 1.0 - self.gamma ** (k - 1)
        self.memory.add(obs, action, ret, next_obs, done, next_mask)
