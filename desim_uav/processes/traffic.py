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
    #: largest 2^K x D table of q precomputed for every joint event state
    TABLE_LIMIT = 1 << 22

    def __init__(self, activation: np.ndarray, n_events: int, rng: np.random.Generator):
        self.p = np.asarray(activation, dtype=float)
        self.rng = rng
        self.S = np.zeros(n_events, dtype=bool)
        self._mask = 0
        d = self.p.shape[0]
        self._table = None
        if (1 << n_events) * d <= self.TABLE_LIMIT:
            states = (np.arange(1 << n_events)[:, None] >> np.arange(n_events)) & 1
            self._table = activation_probability(states, self.p)
        self.q = self._q()
        self._block = np.empty((0, d))
        self._i = 0

    def _q(self) -> np.ndarray:
        if self._table is not None:
            return self._table[self._mask]
        return activation_probability(self.S, self.p)

    def set_event(self, k: int, state: bool) -> None:
        """Record S_k and refresh q (called by the event chains)."""
        self.S[k] = state
        self._mask = (self._mask | (1 << k)) if state else (self._mask & ~(1 << k))
        self.q = self._q()

    def draw(self) -> np.ndarray:
        """W(t), a fresh (D,) boolean array."""
        if self._i >= self._block.shape[0]:
            self._block = self.rng.random((self.BLOCK, self.p.shape[0]))
            self._i = 0
        w = self._block[self._i] < self.q
        self._i += 1
        return w
