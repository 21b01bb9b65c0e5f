"""Sampling event and activity traces straight from the traffic model (no UAVs, no SimPy).

Used to train learned predictors on data that is independent of the
simulated trace they are later evaluated on.
"""

from __future__ import annotations

import numpy as np

from desim_uav.model.holding import GEOMETRIC, alternating_periods
from desim_uav.model.traffic import activation_probability, stationary_on
from desim_uav.streams import stream


def sample_activity(
    eps_on,
    eps_off,
    activation,
    slots: int,
    seed: int,
    *,
    holding: str = GEOMETRIC,
    holding_cv: float = 0.5,
) -> tuple[np.ndarray, np.ndarray]:
    """(W (T, D) int8, S (T, K) int8): K chains from stationarity, W(t) ~ eq. (activation_Prop).

    ``holding`` (``events.holding``) is the law of the on and off periods; the
    default ``"geometric"`` is the Markov chain of eq. (State_Matrix), drawn
    exactly as before. Another law gives each event a stationary alternating
    renewal process (on with probability pi, first period the equilibrium
    residual, then fresh periods; see :mod:`desim_uav.model.holding`).

    Draws from the ``predictor`` stream of ``seed``, never from the simulation's streams.
    """
    rng = stream(seed, "predictor")
    eps_on = np.asarray(eps_on, float)
    eps_off = np.asarray(eps_off, float)
    k = eps_on.size
    s = rng.random(k) < stationary_on(eps_on, eps_off)
    if holding == GEOMETRIC:
        S = np.empty((slots, k), dtype=bool)
        u = rng.random((slots, k))
        for t in range(slots):
            S[t] = s
            s = s ^ (u[t] < np.where(s, eps_off, eps_on))
    else:
        S = np.column_stack(
            [_renewal_trace(bool(s[j]), 1 / eps_off[j], 1 / eps_on[j], holding, holding_cv, slots, rng)
             for j in range(k)]
        ).reshape(slots, k)
    W = rng.random((slots, np.asarray(activation).shape[0])) < activation_probability(S, activation)
    return W.astype(np.int8), S.astype(np.int8)


def _renewal_trace(on: bool, m_on: float, m_off: float, law: str, cv: float, slots: int, rng) -> np.ndarray:
    """(slots,) bool: one stationary alternating renewal path starting in state ``on``."""
    lengths: list[int] = []
    for block in alternating_periods(law, on, m_on, m_off, cv, rng):
        lengths += block
        if sum(lengths) >= slots:
            break
    states = (np.arange(len(lengths)) % 2 == 0) == on  # on, off, on, ... if it starts on
    return np.repeat(states, lengths)[:slots]
