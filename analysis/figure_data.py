"""Pointwise t-bands over replications' per-slot series, and running means.

>>> res = run_replications("paper", "random", 500, 1000, 3, keep_series="all")   # doctest: +SKIP
>>> mean, half = t_band(running_mean(res["_curves"]["avg_age"]))                 # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np

from analysis.confidence import t_quantile


def t_band(values, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Pointwise mean and t half-width over the rows of ``values`` (R, T): mean +- t_{R-1} s / sqrt(R).

    The same interval as :func:`analysis.confidence.t_interval`, column by
    column; zero width with one row.
    """
    x = np.asarray(values, dtype=float)
    if x.ndim == 1:
        x = x[None]
    n = x.shape[0]
    mean = x.mean(axis=0)
    if n < 2:
        return mean, np.zeros_like(mean)
    half = t_quantile(0.5 + level / 2.0, n - 1) * x.std(axis=0, ddof=1) / np.sqrt(n)
    return mean, half


def running_mean(values) -> np.ndarray:
    """(1/t) sum_{s<=t} x(s) along the last axis: the time average up to slot t (Fig. 8a's A-bar)."""
    x = np.asarray(values, dtype=float)
    return np.cumsum(x, axis=-1) / np.arange(1, x.shape[-1] + 1)
