"""Holding-time laws of the hidden on/off events (``events.holding``).

An event k alternates between off periods of mean 1/eps_k^1 slots and on
periods of mean 1/eps_k^0 slots. The law of a period's length is:

``"geometric"`` (the default)
    The paper's model: S_k(t) is the two-state Markov chain of eq.
    (State_Matrix), P(off -> on) = eps^1 and P(on -> off) = eps^0 in every
    slot, so a period of mean m = 1/eps lasts H ~ Geometric(1/m) slots
    (P(H = h) = eps (1 - eps)^(h-1), h >= 1, CV = sqrt(1 - eps)).
``"deterministic"``
    What-if, not in the paper: every period lasts exactly m slots, which must
    be a whole number (see :func:`whole_period`).
``"lognormal"``
    What-if, not in the paper: a variable law of coefficient of variation
    ``cv`` (``events.holding_cv``, read by this law only). With m = 1/eps,
    X = 1 + Y where Y is lognormal with mean m - 1 and standard deviation
    cv * m, and H is the stochastic rounding of X: floor(X) + Bernoulli(frac(X)).
    So E[H] = E[X] = m exactly and H >= 1; Var(H) = Var(X) + E[frac(X)(1 - frac(X))],
    hence cv <= CV(H) <= sqrt(cv^2 + 1/(4 m^2)) (the rounding adds less than
    1/4 to the variance). If m = 1 the period is always 1 slot.

Under the two what-if laws the events are no longer Markov (their periods
keep the means, so the stationary P(S_k = 1) = eps^1 / (eps^1 + eps^0) and the
long-run activity are those of the paper's model), which is what they test:
predictors and policies built on the Markov assumption facing other traffic.

Stationary start: a chain observed from slot 0 must look as if it had always
been running. It is on with probability pi, and the first period is the
equilibrium residual R of the current state's law, P(R = r) = P(H >= r) / E[H],
r >= 1 (:func:`draw_residual`); the later periods are fresh draws of H. For
the geometric law R ~ H (memorylessness), which is why the Markov chain needs
nothing special.

All functions are pure given ``rng`` (a :class:`numpy.random.Generator`).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

GEOMETRIC = "geometric"
DETERMINISTIC = "deterministic"
LOGNORMAL = "lognormal"
HOLDING_LAWS = (GEOMETRIC, DETERMINISTIC, LOGNORMAL)

#: tolerance on m = 1/eps when it must be a whole number of slots, and when m counts as 1
WHOLE_TOL = 1e-9


def whole_period(eps: float, tol: float = WHOLE_TOL) -> int | None:
    """The whole number of slots n = 1/eps if |1/eps - n| <= tol, else ``None`` (also for eps <= 0).

    >>> whole_period(0.0625), whole_period(0.04), whole_period(0.06)
    (16, 25, None)
    """
    if not eps > 0:
        return None
    m = 1.0 / float(eps)
    n = round(m)
    return int(n) if n >= 1 and abs(m - n) <= tol else None


def lognormal_params(mean: float, cv: float) -> tuple[float, float]:
    """(mu, sigma) of the lognormal Y = X - 1, with E[Y] = mean - 1 and sd(Y) = cv * mean; needs mean > 1.

    sigma^2 = log(1 + (cv m / (m - 1))^2), mu = log(m - 1) - sigma^2 / 2.
    """
    m = np.asarray(mean, dtype=float)
    if np.any(m <= 1.0):
        raise ValueError(f"lognormal holding needs a mean > 1 slot (mean 1 is the constant 1), got {mean!r}")
    s2 = np.log1p((cv * m / (m - 1.0)) ** 2)
    mu = np.log(m - 1.0) - s2 / 2.0
    if np.ndim(mu) == 0:
        return float(mu), float(np.sqrt(s2))
    return mu, np.sqrt(s2)


def _means(mean, n: int) -> np.ndarray:
    m = np.broadcast_to(np.asarray(mean, dtype=float), (n,))
    if np.any(~(m >= 1.0 - WHOLE_TOL)):
        raise ValueError(f"a mean holding time must be >= 1 slot, got {mean!r}")
    return m


def _round_stochastic(x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """floor(x) + Bernoulli(frac(x)): an integer with mean x exactly."""
    fl = np.floor(x)
    return (fl + (rng.random(x.shape) < x - fl)).astype(np.int64)


def _lognormal_x(m: np.ndarray, cv: float, rng: np.random.Generator, biased: bool) -> np.ndarray:
    """X = 1 + Y, or the length-biased X* (density x f_X(x) / m) if ``biased``; X = 1 where m = 1."""
    one = m <= 1.0 + WHOLE_TOL
    mm = np.where(one, 2.0, m)  # placeholder parameters where m = 1 (overwritten below)
    mu, sigma = lognormal_params(mm, cv)
    if biased:
        # x f_X(x) / m = (1 + y) f_Y(y) / m: with prob 1/m Y ~ f_Y, else the length-biased
        # lognormal y f_Y(y) / (m - 1), which is lognormal(mu + sigma^2, sigma)
        plain = rng.random(m.shape) < 1.0 / mm
        mu = np.where(plain, mu, mu + sigma**2)
    x = 1.0 + rng.lognormal(mu, sigma)
    return np.where(one, 1.0, x)


def draw_holding(law: str, mean, cv: float, rng: np.random.Generator, n: int) -> np.ndarray:
    """(n,) int64 holding times of ``law``, each >= 1, with means ``mean`` (a scalar or (n,) array).

    ``cv`` is read by ``"lognormal"`` only. ``"geometric"`` draws
    ``rng.geometric(1 / mean)``; ``"deterministic"`` needs whole means and
    uses no randomness.
    """
    m = _means(mean, n)
    if law == GEOMETRIC:
        return rng.geometric(1.0 / m).astype(np.int64)
    if law == DETERMINISTIC:
        return np.rint(m).astype(np.int64)
    if law == LOGNORMAL:
        return _round_stochastic(_lognormal_x(m, cv, rng, biased=False), rng)
    raise ValueError(f"unknown holding law {law!r}; choose one of {', '.join(HOLDING_LAWS)}")


def draw_length_biased(law: str, mean, cv: float, rng: np.random.Generator, n: int) -> np.ndarray:
    """(n,) draws of H*, the period that covers a given slot: P(H* = h) = h P(H = h) / E[H]."""
    m = _means(mean, n)
    if law == DETERMINISTIC:
        return np.rint(m).astype(np.int64)
    if law == LOGNORMAL:
        x = _lognormal_x(m, cv, rng, biased=True)
        # given X* = x, H* = floor(x) + 1 with probability (floor(x) + 1) frac(x) / x, else floor(x)
        fl = np.floor(x)
        up = rng.random(x.shape) < (fl + 1.0) * (x - fl) / x
        return (fl + up).astype(np.int64)
    if law == GEOMETRIC:
        # h eps^2 (1 - eps)^(h-1): the trials to a second success, less one (G1 + G2 - 1)
        p = 1.0 / m
        return (rng.geometric(p) + rng.geometric(p) - 1).astype(np.int64)
    raise ValueError(f"unknown holding law {law!r}; choose one of {', '.join(HOLDING_LAWS)}")


def draw_residual(law: str, mean, cv: float, rng: np.random.Generator, n: int) -> np.ndarray:
    """(n,) equilibrium residuals R, P(R = r) = P(H >= r) / E[H] for r >= 1: the first period of a stationary chain.

    R is uniform on {1, ..., H*} given the length-biased period H*
    (:func:`draw_length_biased`): the slot observed is uniform within the
    period that covers it, and R counts it and the slots left after it. For
    ``"deterministic"`` n: R is uniform on {1, ..., n}; for ``"geometric"``
    R has the law of H itself (drawn directly, one ``rng.geometric`` each).
    """
    m = _means(mean, n)
    if law == GEOMETRIC:
        return rng.geometric(1.0 / m).astype(np.int64)
    h = draw_length_biased(law, m, cv, rng, n)
    return rng.integers(1, h + 1).astype(np.int64)


def residual_pmf(h_sample: np.ndarray, r_max: int) -> np.ndarray:
    """P(R = r) = P(H >= r) / E[H] for r = 1..r_max, estimated from a sample of H (for checks)."""
    h = np.asarray(h_sample)
    counts = np.bincount(h, minlength=r_max + 2)
    tail = counts[::-1].cumsum()[::-1]  # tail[r] = #{H >= r}
    return tail[1 : r_max + 1] / h.sum()


def alternating_periods(law: str, on: bool, m_on: float, m_off: float, cv: float, rng: np.random.Generator,
                        block: int = 64) -> Iterator[list[int]]:
    """Period lengths of one stationary alternating renewal path that starts in state ``on``, in blocks.

    The first block is the equilibrium residual of the starting state's period followed by ``block``
    fresh periods; each later block is ``block`` fresh periods (``block`` even, so a block always
    starts in the same state as the path). ``"deterministic"`` needs whole means (:func:`whole_period`).
    """
    means = (float(m_off), float(m_on))
    if law == DETERMINISTIC:
        whole = [whole_period(1.0 / m) for m in means]
        if None in whole:
            raise ValueError(f'holding = "deterministic" needs whole mean periods, got {means[1]:g} on, {means[0]:g} off')
        means = (float(whole[0]), float(whole[1]))
    return _period_blocks(law, means[on], means[not on], cv, rng, block)  # checked here, drawn lazily


def _period_blocks(law: str, here: float, there: float, cv: float, rng: np.random.Generator,
                   block: int) -> Iterator[list[int]]:
    first = draw_residual(law, here, cv, rng, 1).tolist()
    yield first + draw_holding(law, np.array([there, here] * (block // 2)), cv, rng, block).tolist()
    while True:
        yield draw_holding(law, np.array([there, here] * (block // 2)), cv, rng, block).tolist()
