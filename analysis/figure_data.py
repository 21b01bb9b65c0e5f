"""Replications that keep every run's per-slot series, and pointwise t-bands over them.

:func:`analysis.experiment.run_replications` keeps the series of the first
replication only; a figure with confidence bands over time needs them all.

>>> res = replicate("paper", "random", slots=500, seed=1000, replications=3)   # doctest: +SKIP
>>> mean, half = t_band(running_mean(res["_curves"]["avg_age"]))               # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from analysis.confidence import aggregate, t_quantile
from analysis.experiment import run_once
from desim_uav.metrics import series
from desim_uav.scenario import load_scenario
from policies.registry import resolve_policy


def replicate(
    scenario: Any,
    policy: Any,
    slots: int,
    seed: int,
    replications: int,
    *,
    warmup: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """``replications`` runs with seeds ``seed .. seed+R-1``, as :func:`run_replications`, plus every series.

    Returns
    -------
    dict with the keys of :func:`analysis.experiment.run_replications` (means,
    ``ci95``, ``replications`` with per-run ``seed``) and ``_curves``: for every
    key of :func:`desim_uav.metrics.series` an (R, T') array, one row per
    replication. ``progress(r, R)`` is called after each replication.
    """
    sc = load_scenario(scenario)
    pol, pred = resolve_policy(policy)  # once: a trained run folder is read from disk once
    summaries: list[dict[str, Any]] = []
    curves: dict[str, list[np.ndarray]] = {}
    used = None
    for r in range(replications):
        rec, summ = run_once(sc, pol, slots, seed + r, warmup=warmup, predictor=pred)
        used = rec.meta["predictor"]
        summaries.append({"seed": seed + r, **summ})
        for key, values in series(rec, warmup).items():
            curves.setdefault(key, []).append(values)
        if progress:
            progress(r + 1, replications)
    out: dict[str, Any] = {"scenario": sc.name, "policy": policy if isinstance(policy, str) else pol.name,
                           "predictor": used, "slots": slots, "seed": seed}
    out.update(aggregate([{k: v for k, v in s.items() if k != "seed"} for s in summaries]))
    out["replications"] = summaries
    out["n_replications"] = replications
    out["_curves"] = {k: np.stack(v) for k, v in curves.items()}
    return out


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
