"""Markovian event-driven traffic (Sec. II-B)."""

from __future__ import annotations

import numpy as np


def state_bits(k: int) -> np.ndarray:
    """(2^k, k) 0/1 int8 matrix; row s holds the bits of s (bit j = S_j). Joint event states,
    or joint activity patterns with k = D."""
    return ((np.arange(1 << k)[:, None] >> np.arange(k)) & 1).astype(np.int8)


def stationary_on(eps_on, eps_off) -> np.ndarray:
    """pi_k = eps_k^1 / (eps_k^0 + eps_k^1), the stationary P(S_k = 1) of eq. (State_Matrix)."""
    a = np.asarray(eps_on, dtype=float)
    b = np.asarray(eps_off, dtype=float)
    return a / (a + b)


def activation_probability(s, p) -> np.ndarray:
    """P(w_d = 1 | S) = 1 - prod_k (1 - p_dk)^{S_k}, eq. (activation_Prop).

    Parameters
    ----------
    s : (K,) 0/1 event states, or (T, K) for a whole trace.
    p : (D, K) activation matrix p_dk.

    Returns
    -------
    (D,) or (T, D) probabilities.
    """
    s = np.asarray(s, dtype=bool)
    one_minus = 1.0 - np.asarray(p, dtype=float)
    if s.ndim == 1:
        return 1.0 - np.prod(one_minus[:, s], axis=1)
    # (T, K) -> product over on-events, computed as prod_k where(S_k, 1 - p_dk, 1)
    factors = np.where(s[:, None, :], one_minus[None, :, :], 1.0)
    return 1.0 - np.prod(factors, axis=2)


def next_activation_probability(s, p, eps_on, eps_off) -> np.ndarray:
    """P(w_d(t+1) = 1 | S(t) = s), eq. (activation_t_1) evaluated at the state ``s``.

    1 - prod_k [1 - eps_k^1 + eps_k^1 (1 - p_dk)] if s_k = 0, [eps_k^0 + (1 - eps_k^0)(1 - p_dk)]
    if s_k = 1: event k is on in slot t+1 with probability eps_k^1 or 1 - eps_k^0. The FA plugs in
    its S*(t); the "previous state" MSE reading plugs in the true S(t).

    ``s`` is (K,) or (T, K); returns (D,) or (T, D).
    """
    s = np.asarray(s, dtype=bool)
    p = np.asarray(p, dtype=float)
    stay_off = 1.0 - np.asarray(eps_on, dtype=float) * p  # (D, K): 1 - eps^1 + eps^1 (1 - p)
    stay_on = 1.0 - (1.0 - np.asarray(eps_off, dtype=float)) * p  # eps^0 + (1 - eps^0)(1 - p)
    factors = np.where(s[..., None, :], stay_on, stay_off)  # (..., D, K)
    return 1.0 - np.prod(factors, axis=-1)


def stationary_activity(eps_on, eps_off, p) -> np.ndarray:
    """Long-run P(w_d = 1) = 1 - prod_k (1 - pi_k p_dk): the K chains are independent."""
    pi = stationary_on(eps_on, eps_off)
    return 1.0 - np.prod(1.0 - pi[None, :] * np.asarray(p, dtype=float), axis=1)
