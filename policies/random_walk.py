"""Random walk (RW), the paper's baseline: random moves and random scheduling (Sec. VI)."""

from __future__ import annotations

import numpy as np

from desim_uav.observation import Observation, PolicyContext
from policies.base import Policy


class RandomWalk(Policy):
    """Each UAV schedules a distinct device drawn uniformly and moves uniformly among valid moves.

    With U <= D every device is scheduled with probability U / D in every slot,
    independently of the traffic (the premise of the closed-form RW AoI). The
    devices come from a partial Fisher-Yates shuffle on the policy's own stream.
    """

    name = "random"
    predictor = "stationary"  # it reads no prediction: none is computed for it

    def _reset(self, context: PolicyContext) -> None:
        self._D = context.n_devices
        self._U = context.n_uavs
        self._perm = list(range(self._D))
        #: valid-move mask -> the valid moves, in increasing order
        self._valid: dict[tuple[bool, ...], list[int]] = {}

    def _predict(self, obs: Observation, deterministic: bool) -> np.ndarray:
        U, D = self._U, self._D
        r = self.rng.random(2 * U).tolist()
        perm = self._perm
        action = []
        for u, mask in enumerate(obs.tolist("valid_moves")):
            if u < D:
                j = u + int(r[u] * (D - u))
                perm[u], perm[j] = perm[j], perm[u]
                dev = perm[u]
            else:
                dev = -1
            key = tuple(mask)
            valid = self._valid.get(key)
            if valid is None:
                valid = self._valid[key] = [m for m in range(5) if mask[m]]
            action.append([dev, valid[int(r[U + u] * len(valid))]])
        return np.array(action, dtype=np.int64).reshape(U, 2)
