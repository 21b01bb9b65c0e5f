"""Device activity W(t) given the events S(t) (Sec. II-B, eq. (activation_Prop))."""

from __future__ import annotations

from operator import lt

import numpy as np

from desim_uav.model.traffic import activation_probability, state_bits


class DeviceTraffic:
    """The D devices' activity, drawn once per slot from the traffic stream.

    ``q`` = P(w_d(t) = 1 | S(t)) is recomputed only when an event toggles;
    each slot then costs one comparison of D uniforms with ``q``. Uniforms are
    drawn in blocks, which keeps the trace a function of the seed alone; the
    blocks grow from ``FIRST_BLOCK`` rows to ``BLOCK`` (the stream is read in
    order, so the values do not depend on the block sizes: tested), so that a
    short episode does not pay for a thousand slots of uniforms.

    ``S`` is the current event vector as a tuple of bools (a new tuple at each
    toggle, so a reference taken in one slot stays that slot's S(t)).
    """

    BLOCK = 1024
    FIRST_BLOCK = 64
    #: largest 2^K x D table of q precomputed for every joint event state
    TABLE_LIMIT = 1 << 22
    #: up to this many devices a slot compares Python floats; beyond, one numpy row
    LIST_LIMIT = 48

    def __init__(self, activation: np.ndarray, n_events: int, rng: np.random.Generator):
        self.p = np.asarray(activation, dtype=float)
        self.rng = rng
        self.n_devices = d = self.p.shape[0]
        self._s = [False] * n_events
        self.S: tuple[bool, ...] = tuple(self._s)
        self._mask = 0
        self._table = None
        if (1 << n_events) * d <= self.TABLE_LIMIT:
            self._table = activation_probability(state_bits(n_events), self.p)
        self._lists = d <= self.LIST_LIMIT
        self._set_q()
        self._block = np.empty((0, d))
        self._rows: list[list[float]] = []
        self._i = 0

    def _set_q(self) -> None:
        if self._table is not None:
            self.q = self._table[self._mask]
        else:
            self.q = activation_probability(np.array(self._s), self.p)
        self._q_list = self.q.tolist()

    def set_event(self, k: int, state: bool) -> None:
        """Record S_k and refresh q (called by the event chains)."""
        self._s[k] = bool(state)
        self.S = tuple(self._s)
        self._mask = (self._mask | (1 << k)) if state else (self._mask & ~(1 << k))
        self._set_q()

    def _next_row(self) -> int:
        if self._i >= self._block.shape[0]:
            rows = min(self.BLOCK, max(self.FIRST_BLOCK, 2 * self._block.shape[0]))
            self._block = self.rng.random((rows, self.n_devices))
            self._rows = self._block.tolist() if self._lists else []
            self._i = 0
        i = self._i
        self._i = i + 1
        return i

    def draw_list(self) -> tuple[list[bool], int]:
        """W(t) as a fresh list of D bools, and the number of active devices.

        Each call consumes one slot's row of uniforms.
        """
        i = self._next_row()
        if self._lists:
            w = list(map(lt, self._rows[i], self._q_list))
            return w, sum(w)
        row = self._block[i] < self.q
        return row.tolist(), int(np.count_nonzero(row))
