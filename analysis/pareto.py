"""Pareto efficiency of the trade-off points of Fig. 9c (AoI against power against regret)."""

from __future__ import annotations

import numpy as np


def pareto_efficient(costs) -> np.ndarray:
    """Which rows of ``costs`` (n, m), every column to be minimised, no other row dominates.

    Row j dominates row i when it is no worse in every column and better in one;
    equal rows do not dominate each other (both stay efficient).
    """
    c = np.asarray(costs, dtype=float)
    if c.ndim != 2:
        raise ValueError(f"costs must be (n, m), got shape {c.shape}")
    no_worse = (c[None, :, :] <= c[:, None, :]).all(axis=2)  # [i, j]: row j no worse than row i
    better = (c[None, :, :] < c[:, None, :]).any(axis=2)
    return ~(no_worse & better).any(axis=1)
