"""The joint event chain over the 2^K states of S(t), as the forward algorithm sees it (Sec. IV-A).

State ``s`` is an integer whose bit k is S_k. The K chains are independent, so
the joint transition matrix is the Kronecker product of the K 2x2 matrices of
eq. (State_Matrix); given S, the devices are independent with
q_d(S) = 1 - prod_k (1 - p_dk)^{S_k} (eq. (activation_Prop)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from desim_uav.errors import DesimError
from desim_uav.model.traffic import activation_probability, state_bits, stationary_on
from desim_uav.scenario.validate import joint_table_error

#: Above this many joint states the dense 2^K x 2^K matrix is never formed.
DENSE_LIMIT = 64


def chain_matrix(eps_on: float, eps_off: float) -> np.ndarray:
    """P_S of eq. (State_Matrix): rows are S_k(t) = 0, 1; columns S_k(t+1)."""
    return np.array([[1.0 - eps_on, eps_on], [eps_off, 1.0 - eps_off]])


@dataclass(frozen=True)
class JointChain:
    """The hidden Markov model of the traffic, over joint event states.

    Attributes
    ----------
    eps_on, eps_off : (K,)
    activation : (D, K) p_dk
    q : (2^K, D) P(w_d = 1 | S = s)
    log_q, log_1mq : (2^K, D) their logs (-inf where impossible)
    init : (2^K,) the stationary distribution (the chains start there)
    """

    eps_on: np.ndarray
    eps_off: np.ndarray
    activation: np.ndarray
    q: np.ndarray
    log_q: np.ndarray
    log_1mq: np.ndarray
    init: np.ndarray

    @classmethod
    def from_params(cls, eps_on, eps_off, activation) -> JointChain:
        eps_on = np.asarray(eps_on, dtype=float).ravel()
        eps_off = np.asarray(eps_off, dtype=float).ravel()
        p = np.asarray(activation, dtype=float)
        if p.ndim != 2 or p.shape[1] != eps_on.size or eps_off.size != eps_on.size:
            raise DesimError(
                f"activation has shape {p.shape} but eps_on has {eps_on.size} and eps_off "
                f"{eps_off.size} values; expected activation D x K with K = len(eps_on)"
            )
        if np.any((eps_on + eps_off) <= 0):
            raise DesimError("an event has eps_on = eps_off = 0; it has no stationary distribution")
        k = eps_on.size
        too_big = joint_table_error(p.shape[0], k)
        if too_big:
            raise DesimError(too_big)
        q = activation_probability(state_bits(k), p)
        with np.errstate(divide="ignore"):
            log_q = np.log(q)
            log_1mq = np.log1p(-q)
        pi = stationary_on(eps_on, eps_off)
        bits = state_bits(k)
        init = np.prod(np.where(bits == 1, pi, 1.0 - pi), axis=1)
        return cls(eps_on, eps_off, p, q, log_q, log_1mq, init)

    @property
    def n_events(self) -> int:
        return self.eps_on.size

    @property
    def n_devices(self) -> int:
        return self.activation.shape[0]

    @property
    def n_states(self) -> int:
        return 1 << self.n_events

    def dense_transition(self) -> np.ndarray:
        """The 2^K x 2^K joint matrix, kron over events (bit K-1 is the slowest index)."""
        m = np.ones((1, 1))
        for k in reversed(range(self.n_events)):
            m = np.kron(m, chain_matrix(self.eps_on[k], self.eps_off[k]))
        return m

    def propagate(self, dist: np.ndarray) -> np.ndarray:
        """dist @ P without forming P: one 2x2 contraction per event, O(K 2^K) per row.

        ``dist`` is (..., 2^K); works on a batch of rows. For bit j the row is
        viewed as (..., 2^(K-1-j), 2, 2^j) and P_j^T is applied to the middle axis.
        """
        k, n = self.n_events, self.n_states
        lead = dist.shape[:-1]
        x = dist
        for j in range(k):
            v = x.reshape(lead + (n >> (j + 1), 2, 1 << j))
            x = np.matmul(self._chain_t[j], v)
        return x.reshape(lead + (n,))

    @property
    def _chain_t(self) -> list[np.ndarray]:
        cached = self.__dict__.get("_chain_t_cache")
        if cached is None:
            cached = [chain_matrix(a, b).T.copy() for a, b in zip(self.eps_on, self.eps_off, strict=True)]
            object.__setattr__(self, "_chain_t_cache", cached)
        return cached

    def log_likelihood(self, w: np.ndarray, seen: np.ndarray | None = None) -> np.ndarray:
        """log P(W(t) | S = s) for rows ``w`` (T, D) 0/1: (T, 2^K).

        ``seen`` (T, D) bool restricts the product to the devices the BS
        observed (the other factors are marginalised out, i.e. equal 1).
        """
        w = np.asarray(w, dtype=float)
        if seen is None:
            weights, offset = self.emission_weights
            return w @ weights + offset
        lq, l1 = self._finite_logs
        seen = np.asarray(seen, dtype=float)
        return (w * seen) @ lq.T + ((1.0 - w) * seen) @ l1.T

    @property
    def emission_weights(self) -> tuple[np.ndarray, np.ndarray]:
        """(D, 2^K) and (2^K,): log P(W | S = s) = W @ weights + offset when every device is seen.

        sum_d w_d log q + (1 - w_d) log(1 - q) = w @ (log q - log(1 - q)) + sum_d log(1 - q).
        """
        cached = self.__dict__.get("_emission_weights_cache")
        if cached is None:
            lq, l1 = self._finite_logs
            cached = (np.ascontiguousarray((lq - l1).T), l1.sum(axis=1))
            object.__setattr__(self, "_emission_weights_cache", cached)
        return cached

    @property
    def _finite_logs(self) -> tuple[np.ndarray, np.ndarray]:
        """log q and log(1 - q) with -inf replaced by -1e250, so that 0 * log 0 counts as 0."""
        cached = self.__dict__.get("_finite_logs_cache")
        if cached is None:
            cached = (
                np.where(np.isfinite(self.log_q), self.log_q, -1e250),
                np.where(np.isfinite(self.log_1mq), self.log_1mq, -1e250),
            )
            object.__setattr__(self, "_finite_logs_cache", cached)
        return cached
