"""The forward algorithm (FA) of Sec. IV-A and the exact Bayesian predictive filter.

Both run the scaled forward recursion over the 2^K joint event states:

    pred_t(s)  = P(S(t) = s | W(0..t-1))          (pred_0 = stationary)
    f_t(s)     ∝ pred_t(s) P(W(t) | S(t) = s)     eq. (alpha_equation), normalised
    pred_t+1   = f_t P                            (Kronecker structure of P)

and differ in the prediction they output for slot t:

* **bayes** (exact): P(w_d(t) = 1 | W(0..t-1)) = sum_s pred_t(s) q_d(s).
  This is the best any predictor can do when the model is known.
* **fa** (the paper): S*(t-1) = argmax_s f_{t-1}(s), eq. (most_likely_S), then
  eq. (activation_t_1): 1 - prod_k [1 - eps_k^1 p_dk if S*_k = 0 else 1 - (1 - eps_k^0) p_dk].

Emissions are evaluated in the log domain and exponentiated after subtracting
each row's maximum, so no number of devices underflows; every distribution is
renormalised at each step ("scaling").

Batch mode uses the fact that pred_{t+1} ∝ pred_t G_t with G_t = diag(lik_t) P:
for small state spaces the products of G over chunks of slots are formed in
parallel with numpy, then chained, then expanded (a chunked prefix scan), so a
200 000-slot trace costs a few dozen vectorised steps instead of 200 000
Python iterations. Larger state spaces use a sequential loop over slots with
the Kronecker-structured propagation, O(K 2^K) per slot.
"""

from __future__ import annotations

import numpy as np

from desim_uav.errors import DesimError
from desim_uav.model.traffic import next_activation_probability
from desim_uav.prediction.joint import DENSE_LIMIT, JointChain, state_bits

#: state spaces up to this size use the chunked scan in batch mode
SCAN_LIMIT = 16
CHUNK = 64
#: slots of emissions materialised at once (bounds memory for large 2^K)
LL_BLOCK = 8192


def _emissions(chain: JointChain, w: np.ndarray, seen: np.ndarray | None, start: int) -> tuple[np.ndarray, np.ndarray]:
    """(lik, log_scale) for a block: lik_t(s) = exp(ll_t(s) - max_s ll_t(s))."""
    ll = chain.log_likelihood(w, seen)
    m = ll.max(axis=1)
    bad = m < -1e200
    if np.any(bad):
        t = start + int(np.argmax(bad))
        raise DesimError(
            f"slot {t}: the observed activity is impossible under the model (some device is active "
            "although no event can activate it); check the trace's activation matrix"
        )
    return np.exp(ll - m[:, None]), m


def fa_table(chain: JointChain) -> np.ndarray:
    """(2^K, D): eq. (activation_t_1) for every possible S*(t)."""
    return next_activation_probability(state_bits(chain.n_events), chain.activation, chain.eps_on, chain.eps_off)


def _scan(chain: JointChain, lik: np.ndarray) -> np.ndarray:
    """pred rows (T, S) from emission rows by the chunked prefix scan (small S)."""
    T, S = lik.shape
    P = chain.dense_transition()
    L = CHUNK
    B = -(-T // L)
    pad = B * L - T
    if pad:
        lik = np.vstack([lik, np.ones((pad, S))])
    lik = lik.reshape(B, L, S)

    def G(j: int) -> np.ndarray:  # (B, S, S): diag(lik_t) P for the j-th slot of every chunk
        return lik[:, j, :, None] * P[None]

    # 1. the product of each chunk's G, in parallel over chunks
    M = np.broadcast_to(np.eye(S), (B, S, S)).copy()
    for j in range(L):
        M = M @ G(j)
        M /= M.sum(axis=(1, 2), keepdims=True)
    # 2. chain the chunks: the prediction at each chunk's first slot
    starts = np.empty((B, S))
    v = chain.init.copy()
    for b in range(B):
        starts[b] = v
        v = v @ M[b]
        v /= v.sum()
    # 3. expand inside every chunk, in parallel over chunks
    pred = np.empty((B, L, S))
    x = starts
    for j in range(L):
        pred[:, j] = x
        x = np.einsum("bs,bst->bt", x, G(j))
        x /= x.sum(axis=1, keepdims=True)
    return pred.reshape(B * L, S)[:T]


def _sequential(chain: JointChain, w: np.ndarray, seen: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    T = w.shape[0]
    S = chain.n_states
    pred = np.empty((T, S))
    filt = np.empty((T, S))
    logc = np.empty(T)
    dense = chain.dense_transition() if S <= DENSE_LIMIT else None
    v = chain.init.copy()
    for t0 in range(0, T, LL_BLOCK):
        t1 = min(T, t0 + LL_BLOCK)
        lik, m = _emissions(chain, w[t0:t1], None if seen is None else seen[t0:t1], t0)
        for i in range(t1 - t0):
            pred[t0 + i] = v
            f = v * lik[i]
            c = f.sum()
            f /= c
            filt[t0 + i] = f
            logc[t0 + i] = np.log(c) + m[i]
            v = f @ dense if dense is not None else chain.propagate(f)
    return pred, filt, logc


def forward(chain: JointChain, w, seen=None) -> dict[str, np.ndarray | float]:
    """Run the scaled forward recursion over a whole trace.

    Parameters
    ----------
    chain : the model.
    w : (T, D) 0/1 activity W(t).
    seen : optional (T, D) bool, the devices whose activity the BS observed.

    Returns
    -------
    dict with ``pred`` (T, 2^K) P(S(t) | W(0..t-1)), ``filtered`` (T, 2^K)
    P(S(t) | W(0..t)) and ``loglik`` log P(W(0..T-1)).
    """
    w = np.asarray(w)
    if w.ndim != 2 or w.shape[1] != chain.n_devices:
        raise DesimError(
            f"activity W has shape {w.shape} but the model has {chain.n_devices} devices; "
            "expected a T x D array"
        )
    if w.shape[0] == 0:
        raise DesimError("activity W has no slots")
    S = chain.n_states
    if S <= SCAN_LIMIT and w.shape[0] > 4 * CHUNK:
        lik, m = [], []
        for t0 in range(0, w.shape[0], LL_BLOCK):
            sl = slice(t0, t0 + LL_BLOCK)
            a, b = _emissions(chain, w[sl], None if seen is None else np.asarray(seen)[sl], t0)
            lik.append(a)
            m.append(b)
        lik = np.vstack(lik)
        m = np.concatenate(m)
        pred = _scan(chain, lik)
        f = pred * lik
        c = f.sum(axis=1)
        filt = f / c[:, None]
        loglik = float(np.sum(np.log(c) + m))
        return {"pred": pred, "filtered": filt, "loglik": loglik}
    pred, filt, logc = _sequential(chain, w, None if seen is None else np.asarray(seen))
    return {"pred": pred, "filtered": filt, "loglik": float(logc.sum())}


def predict(chain: JointChain, w, method: str = "bayes", seen=None) -> np.ndarray:
    """(T, D): row t is the prediction for slot t from W(0..t-1); row 0 from the stationary law."""
    res = forward(chain, w, seen)
    if method == "bayes":
        return res["pred"] @ chain.q
    if method == "fa":
        out = np.empty((np.asarray(w).shape[0], chain.n_devices))
        out[0] = chain.init @ chain.q
        table = fa_table(chain)
        out[1:] = table[np.argmax(res["filtered"][:-1], axis=1)]
        return out
    raise DesimError(f"unknown forward-algorithm method {method!r}; choose fa or bayes")


#: activity patterns whose emission likelihoods are kept per chain of at most DENSE_LIMIT states
#: (at most 2 MB; D = 10 on `paper`: ~50 patterns occur)
LIKELIHOOD_PATTERNS = 4096


def _online_tables(chain: JointChain) -> tuple[np.ndarray | None, np.ndarray, dict]:
    """What every :class:`OnlineFilter` of ``chain`` reads and never changes, built once per chain object:
    the dense transition matrix (small 2^K), the FA table, and the emission likelihoods by activity pattern."""
    cached = chain.__dict__.get("_online_cache")
    if cached is None:
        dense = chain.dense_transition() if chain.n_states <= DENSE_LIMIT else None
        cached = (dense, fa_table(chain), {})
        object.__setattr__(chain, "_online_cache", cached)
    return cached


class OnlineFilter:
    """The same recursion, one slot at a time (inside a simulation)."""

    def __init__(self, chain: JointChain, method: str):
        if method not in ("fa", "bayes"):
            raise DesimError(f"unknown method {method!r}; choose fa or bayes")
        self.chain = chain
        self.method = method
        dense, fa, self._lik = _online_tables(chain)
        self._dense = dense
        self._fa = fa if method == "fa" else None
        self.reset()

    def reset(self) -> None:
        self.pred = self.chain.init.copy()
        self._prob = self.pred @ self.chain.q

    def prob(self) -> np.ndarray:
        """(D,) the prediction for the coming slot."""
        return self._prob

    def update(self, w: np.ndarray, seen: np.ndarray | None = None) -> None:
        """Condition on the slot's activity (only ``seen`` devices, if given) and step forward."""
        if seen is None:  # the common case, in a few vector operations
            a = np.asarray(w)
            key = (a.dtype.char, a.tobytes())
            lik = self._lik.get(key)
            if lik is None:  # P(W | state) up to a factor, kept per activity pattern (few recur)
                weights, offset = self.chain.emission_weights
                ll = np.dot(np.asarray(a, dtype=float), weights) + offset  # np.dot: `@` without the ufunc dispatch
                top = ll.max()
                if top < -1e200:
                    _emissions(self.chain, a[None], None, 0)  # raises the message
                lik = np.exp(ll - top)
                if len(self._lik) < LIKELIHOOD_PATTERNS and self._dense is not None:
                    self._lik[key] = lik
            f = self.pred * lik
        else:
            lik, _ = _emissions(self.chain, np.asarray(w)[None], np.asarray(seen)[None], 0)
            f = self.pred * lik[0]
        f /= f.sum()
        self.pred = np.dot(f, self._dense) if self._dense is not None else self.chain.propagate(f)
        self._prob = np.dot(self.pred, self.chain.q) if self.method == "bayes" else self._fa[int(np.argmax(f))]
