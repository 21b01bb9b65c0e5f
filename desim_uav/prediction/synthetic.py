"""Sampling event and activity traces straight from the traffic model (no UAVs, no SimPy).

Used to train learned predictors on data that is independent of the
simulated trace they are later evaluated on.
"""

from __future__ import annotations

import numpy as np

from desim_uav.model.traffic import activation_probability, stationary_on
from desim_uav.streams import stream


def sample_activity(eps_on, eps_off, activation, slots: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(W (T, D) int8, S (T, K) int8): K chains from stationarity, W(t) ~ eq. (activation_Prop).

    Draws from the ``predictor`` stream of ``seed``, never from the simulation's streams.
    """
    rng = stream(seed, "predictor")
    eps_on = np.asarray(eps_on, float)
    eps_off = np.asarray(eps_off, float)
    k = eps_on.size
    s = rng.random(k) < stationary_on(eps_on, eps_off)
    S = np.empty((slots, k), dtype=bool)
    u = rng.random((slots, k))
    for t in range(slots):
        S[t] = s
        s = s ^ (u[t] < np.where(s, eps_off, eps_on))
    W = rng.random((slots, np.asarray(activation).shape[0])) < activation_probability(S, activation)
    return W.astype(np.int8), S.astype(np.int8)
