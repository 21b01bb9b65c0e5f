"""Replications and Student-t confidence intervals (as Ciw validates against theory)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class ConfidenceInterval:
    """mean +- half_width at ``level``, from ``n`` independent replications."""

    mean: float
    half_width: float
    n: int
    level: float = 0.95

    @property
    def low(self) -> float:
        return self.mean - self.half_width

    @property
    def high(self) -> float:
        return self.mean + self.half_width

    def contains(self, value: float) -> bool:
        return self.low <= value <= self.high

    def as_dict(self) -> dict[str, float]:
        return {"mean": self.mean, "low": self.low, "high": self.high, "half_width": self.half_width}


def t_quantile(p: float, df: int) -> float:
    """Student's t quantile; scipy is imported here, not at start-up (a single run needs no interval)."""
    from scipy.special import stdtrit

    return float(stdtrit(df, p))


def t_interval(values, level: float = 0.95) -> ConfidenceInterval:
    """mean +- t_{(1+level)/2, n-1} s / sqrt(n); zero width for one value or no spread."""
    x = np.asarray(values, dtype=float)
    n = x.size
    if n == 0:
        raise ValueError("need at least one replication")
    m = float(x.mean())
    if n == 1:
        return ConfidenceInterval(m, 0.0, 1, level)
    s = float(x.std(ddof=1))
    hw = t_quantile(0.5 + level / 2.0, n - 1) * s / math.sqrt(n)
    return ConfidenceInterval(m, hw, n, level)


def aggregate(summaries: list[dict[str, Any]], level: float = 0.95) -> dict[str, Any]:
    """Means over replications with per-replication values and t-intervals beside them."""
    keys = [k for k, v in summaries[0].items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
    out: dict[str, Any] = {}
    ci: dict[str, dict[str, float]] = {}
    for k in keys:
        vals = [s[k] for s in summaries]
        iv = t_interval(vals, level)
        out[k] = iv.mean
        ci[k] = iv.as_dict()
    out["ci95" if level == 0.95 else f"ci{int(level * 100)}"] = ci
    out["replications"] = summaries
    return out


def paired_differences(results: list[dict[str, Any]], keys, level: float = 0.95) -> None:
    """Add ``paired`` to each result: its per-seed difference from ``results[0]``, with t-intervals.

    Under common random numbers replication r of every policy sees the same
    traffic, so the difference of two policies is estimated far more tightly
    from the per-seed differences than from two independent intervals.
    Needs the same seeds in every result (``replications`` lists); a result
    without them is left alone.
    """
    base = results[0]
    if "replications" not in base:
        return
    seeds = [r["seed"] for r in base["replications"]]
    for res in results[1:]:
        reps = res.get("replications")
        if not reps or [r["seed"] for r in reps] != seeds:
            continue
        res["paired"] = {"baseline": base["policy"]}
        for k in keys:
            d = np.subtract([r[k] for r in reps], [r[k] for r in base["replications"]])
            res["paired"][k] = t_interval(d, level).as_dict()


def control_variate_interval(values, controls, control_mean: float, level: float = 0.95) -> ConfidenceInterval:
    """t-interval for E[Y] from replications (Y_r, X_r) with a control X of known mean mu.

    The controlled estimate is the intercept of the least-squares line
    Y = a + b (X - mu): a = Ybar - b (Xbar - mu), with standard error
    s sqrt(1/R + (Xbar - mu)^2 / S_xx), s^2 = SSE / (R - 2), and t on R - 2
    degrees of freedom (Lavenberg and Welch's regression control variate,
    exact under joint normality of (Y, X)). The interval is valid whatever X
    is, so long as E[X] = mu; an X strongly correlated with Y makes it much
    narrower than :func:`t_interval` on Y alone (variance x (1 - rho^2)).
    Needs R >= 3 replications whose controls are not all equal.
    """
    y = np.asarray(values, dtype=float)
    x = np.asarray(controls, dtype=float) - control_mean
    n = y.size
    if n < 3 or x.size != n:
        raise ValueError("need at least three replications, each with one control value")
    xc = x - x.mean()
    sxx = float(xc @ xc)
    if sxx <= 0:
        raise ValueError("the control does not vary over the replications")
    b = float(xc @ (y - y.mean())) / sxx
    a = float(y.mean() - b * x.mean())
    resid = y - a - b * x
    s2 = float(resid @ resid) / (n - 2)
    se = math.sqrt(s2 * (1.0 / n + float(x.mean()) ** 2 / sxx))
    hw = t_quantile(0.5 + level / 2.0, n - 2) * se
    return ConfidenceInterval(a, hw, n, level)


def nested(results: list[dict[str, Any]], training_seeds, level: float = 0.95) -> dict[str, Any]:
    """One learned policy's evaluations, one ``run_replications`` result per training seed, as one result.

    The training seed is the unit: each metric's mean is the mean of the per-training-seed means and
    its interval (``ci95``) is the t-interval over them (``per_training_seed``); the evaluation seeds
    are nested in it. ``replications`` holds, per evaluation seed, the mean over training seeds, so
    :func:`paired_differences` still pairs every evaluation seed with a baseline's; ``_curves`` (where
    kept) stacks every training seed's rows. With one training seed the result is that seed's.
    """
    seeds = list(training_seeds)
    if len(results) != len(seeds):
        raise ValueError(f"{len(results)} results for {len(seeds)} training seeds")
    if len(results) == 1:
        return {**results[0], "training_seeds": seeds}
    results = [_replicated(r) for r in results]
    first = results[0]
    if any([s["seed"] for s in r["replications"]] != [s["seed"] for s in first["replications"]] for r in results):
        raise ValueError("every training seed's agent must be evaluated on the same seeds")
    keys = list(first["ci95"])
    out: dict[str, Any] = {k: v for k, v in first.items() if k not in (*keys, "ci95", "replications", "_curves",
                                                                          "paired")}
    out["training_seeds"] = seeds
    out["per_training_seed"] = {k: [float(r[k]) for r in results] for k in keys}
    ci: dict[str, dict[str, float]] = {}
    for k in keys:
        iv = t_interval(out["per_training_seed"][k], level)
        out[k] = iv.mean
        ci[k] = iv.as_dict()
    out["ci95" if level == 0.95 else f"ci{int(level * 100)}"] = ci
    out["replications"] = [{"seed": rep["seed"], **{k: float(np.mean([r["replications"][i][k] for r in results]))
                                                     for k in keys}}
                           for i, rep in enumerate(first["replications"])]
    if "_curves" in first:
        out["_curves"] = {k: np.concatenate([r["_curves"][k] for r in results]) for k in first["_curves"]}
    return out


def _replicated(result: dict[str, Any]) -> dict[str, Any]:
    """A one-replication result of ``run_replications`` (its means are the run's values) in the form of several:
    ``ci95`` and ``replications`` added."""
    if "ci95" in result:
        return result
    keys = [k for k, v in result.items() if isinstance(v, (int, float)) and not isinstance(v, bool)
            and k not in ("seed", "slots", "n_replications")]
    return {**result, "ci95": {k: t_interval([result[k]]).as_dict() for k in keys},
            "replications": [{"seed": result["seed"], **{k: result[k] for k in keys}}]}
