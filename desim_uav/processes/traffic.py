"""Device activity W(t) given the events S(t) (Sec. II-B, eq. (activation_Prop))."""

from __future__ import annotations

import numpy as np

from desim_uav.model.traffic import activation_probability


class DeviceTraffic:
    """The D devices' activity, drawn once per slot from the traffic stream.

    ``q`` = P(w_d(t) = 1 | S(t)) is recomputed only when an event toggles;
    each slot then costs one comparison of D uniforms with ``q``. Uniforms are
    drawn in blocks, which keeps the trace a function of the seed alone.
    """

    BLOCK = 1024

    def __init__(self, activation: np.ndarray, n_events: int, rng: np.random.Generator):
        self.p = np.asarray(activation, dtype=float)
        self.rng = rng
        self.S = np.zeros(n_events, dtype=bool)
        self.q = np.zeros(self.p.shape[0])
        self._block = np.empty((0, self.p.shape[0]))
        self._i = 0

    def set_event(self, k: int, state: bool) -> None:
        """Record S_k and refresh q (called by the event chains)."""
        self.S[k] = state
        self.q = activation_probability(self.S, self.p)

    def draw(self) -> np.ndarray:
        """W(t), a fresh (D,) boolean array."""
        if self._i >= self._block.shape[0]:
            self._block = self.rng.random((self.BLOCK, self.p.shape[0]))
            self._i = 0
        w = self._block[self._i] < self.q
        self._i += 1
        return w
