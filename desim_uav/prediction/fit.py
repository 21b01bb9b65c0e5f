"""Baum-Welch (EM) estimation of eps_k^1, eps_k^0 and p_dk from an activity trace W.

The BS rarely knows the model. EM runs on the joint 2^K-state chain:

E-step
    The forward pass (:func:`desim_uav.prediction.forward.forward`) and a scaled
    backward pass give gamma_t(s) = P(S(t) = s | W) and the expected joint
    transitions sum_t xi_t(s, s').
M-step, transitions
    For each event k the expected counts of 0->1 and 1->0 moves, read off
    sum_t xi_t by marginalising the other events:
    eps_k^1 = E[#(0->1)] / E[#(0 at t < T-1)],  eps_k^0 likewise.
M-step, activations (noisy-OR)
    Device d is active iff some on-event k activated it (latent z_dk ~ Bern(p_dk)).
    Given S = s and w_d = 1, E[z_dk] = s_k p_dk / q_d(s); given w_d = 0 every z is 0. So
    p_dk <- p_dk * sum_t sum_s gamma_t(s) w_d(t) s_k / q_d(s) / sum_t P(S_k(t) = 1 | W),
    the exact EM update for the latent-z model, which never decreases the likelihood.

The events are exchangeable, so the estimate is identified up to a relabelling
(permutation) of the events; :func:`match_events` aligns it with a reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import permutations

import numpy as np

from desim_uav.errors import DesimError
from desim_uav.prediction.forward import _emissions, forward
from desim_uav.prediction.joint import JointChain, state_bits


@dataclass(frozen=True)
class FitResult:
    chain: JointChain
    loglik: float
    history: list[float]
    iterations: int
    converged: bool


def _backward(P: np.ndarray, lik: np.ndarray) -> np.ndarray:
    """Scaled backward messages b_t(s) ∝ P(W(t+1..T-1) | S(t) = s), each row normalised."""
    T, S = lik.shape
    beta = np.empty((T, S))
    b = np.ones(S) / S
    for t in range(T - 1, -1, -1):
        beta[t] = b
        b = P @ (lik[t] * b)
        b /= b.sum()
    return beta


def _estep(chain: JointChain, w: np.ndarray, block: int = 2048):
    """gamma (T, 2^K), sum_t xi_t (2^K, 2^K) and log P(W)."""
    res = forward(chain, w)
    lik, _ = _emissions(chain, w, None, 0)
    P = chain.dense_transition()
    beta = _backward(P, lik)
    gamma = res["filtered"] * beta
    gamma /= gamma.sum(axis=1, keepdims=True)
    # xi_t(s, s') ∝ f_t(s) P(s, s') lik_{t+1}(s') b_{t+1}(s'), normalised per t; summed in blocks
    left, right = res["filtered"][:-1], lik[1:] * beta[1:]
    xi = np.zeros_like(P)
    for t0 in range(0, left.shape[0], block):
        num = left[t0 : t0 + block, :, None] * P[None] * right[t0 : t0 + block, None, :]
        num /= num.sum(axis=(1, 2), keepdims=True)
        xi += num.sum(axis=0)
    return gamma, xi, res["loglik"]


def _mstep(chain: JointChain, w: np.ndarray, gamma: np.ndarray, xi: np.ndarray, floor: float) -> JointChain:
    k = chain.n_events
    bits = state_bits(k).astype(bool)
    eps_on = np.empty(k)
    eps_off = np.empty(k)
    for j in range(k):
        off_from, on_from = ~bits[:, j], bits[:, j]
        n01 = xi[np.ix_(off_from, on_from)].sum()
        n00 = xi[np.ix_(off_from, off_from)].sum()
        n10 = xi[np.ix_(on_from, off_from)].sum()
        n11 = xi[np.ix_(on_from, on_from)].sum()
        eps_on[j] = n01 / max(n01 + n00, 1e-300)
        eps_off[j] = n10 / max(n10 + n11, 1e-300)
    eps_on = np.clip(eps_on, floor, 1 - floor)
    eps_off = np.clip(eps_off, floor, 1 - floor)
    q = np.clip(chain.q, 1e-300, None)  # (S, D)
    a = gamma.T @ np.asarray(w, dtype=float)  # (S, D): sum_t gamma_t(s) w_d(t)
    ez = chain.activation * ((a / q).T @ bits.astype(float))  # (D, K)
    occupancy = gamma.sum(axis=0) @ bits.astype(float)  # (K,) sum_t P(S_k = 1)
    p = np.clip(ez / np.maximum(occupancy, 1e-300)[None, :], floor, 1 - floor)
    return JointChain.from_params(eps_on, eps_off, p)


def baum_welch(
    w,
    n_events: int,
    *,
    init: JointChain | None = None,
    n_init: int = 3,
    max_iter: int = 200,
    tol: float = 1e-6,
    seed: int = 0,
    floor: float = 1e-4,
) -> FitResult:
    """Estimate (eps_on, eps_off, p) from activity ``w`` (T, D) by EM.

    ``n_init`` random starts (or one from ``init``); the best final
    log-likelihood wins. Stops when the relative likelihood gain is below ``tol``.
    """
    w = np.asarray(w)
    if w.ndim != 2 or w.shape[0] < 2:
        raise DesimError(f"--fit needs a T x D activity trace with T >= 2, got shape {w.shape}")
    if n_events < 1 or (1 << n_events) > 256:
        raise DesimError(f"--fit supports 1 <= K <= 8 events, got K = {n_events}")
    rng = np.random.default_rng(seed)
    starts = [init] if init is not None else []
    d = w.shape[1]
    while len(starts) < max(1, n_init):
        starts.append(
            JointChain.from_params(rng.uniform(0.05, 0.4, n_events), rng.uniform(0.05, 0.4, n_events), rng.uniform(0.2, 0.8, (d, n_events)))
        )
    best: FitResult | None = None
    for chain in starts:
        history: list[float] = []
        converged = False
        for _ in range(max_iter):
            gamma, xi, ll = _estep(chain, w)
            history.append(ll)
            if len(history) > 1 and abs(history[-1] - history[-2]) <= tol * abs(history[-2]):
                converged = True
                break
            chain = _mstep(chain, w, gamma, xi, floor)
        res = FitResult(chain, history[-1], history, len(history), converged)
        if best is None or res.loglik > best.loglik:
            best = res
    return best


def match_events(fitted: JointChain, reference: JointChain) -> tuple[JointChain, tuple[int, ...]]:
    """Relabel ``fitted``'s events to best match ``reference`` (least squared error on p_dk)."""
    k = reference.n_events
    best, best_perm = np.inf, tuple(range(k))
    for perm in permutations(range(k)):
        err = np.sum((fitted.activation[:, perm] - reference.activation) ** 2)
        if err < best:
            best, best_perm = err, perm
    idx = list(best_perm)
    return JointChain.from_params(fitted.eps_on[idx], fitted.eps_off[idx], fitted.activation[:, idx]), best_perm
