"""``desim-uav sweep plot``: each metric against each varied key, one line per policy.

A point is the mean over independent units with a 95 % Student-t band
(:func:`analysis.confidence.t_interval`). The unit is the seed for a policy
that is not learned, and the training seed for a learned one (``drl@P``): each
agent's runs are first averaged over its evaluation seeds, which are nested in
it, so the band says how much another training would move the point. When
several keys vary, the plot against key k shows the *marginal* effect of k:
each unit first averages the metric over every combination of the other keys,
and the band is taken over those per-unit averages (the other keys' values
are held to the same design for every point). With no varied key, each metric
is a bar per policy.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from analysis.confidence import t_interval
from analysis.plots import BAR_METRICS, plt, save_figure
from analysis.sweep.store import SweepStore
from desim_uav.errors import DesimError
from desim_uav.metrics import SUMMARY_METRICS

DEFAULT_METRICS = ("ergodic_age", "ergodic_power_w", "accumulative_regret")
_LABELS = {key: (label, scale) for key, label, scale in BAR_METRICS}


def _key(v: Any) -> str:
    return json.dumps(v, sort_keys=True)


def _numeric(values) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


def unit(record: dict[str, Any]) -> int:
    """The independent unit a run belongs to: its training seed if it is learned, else its seed."""
    return record["seed"] if record.get("train_seed") is None else record["train_seed"]


def unit_interval(records: list[dict[str, Any]], metric: str, policy: str, key: str | None = None,
                  value: Any = None):
    """The t-interval over units (:func:`unit`) of ``policy``'s metric (at ``key = value`` when given),
    each unit's runs averaged first."""
    per_unit: dict[int, list[float]] = defaultdict(list)
    for r in records:
        if r["policy"] == policy and (key is None or _key(r["vary"][key]) == _key(value)):
            v = r["summary"].get(metric)
            if v is not None:
                per_unit[unit(r)].append(float(v))
    if not per_unit:
        return None
    return t_interval([sum(v) / len(v) for v in per_unit.values()])


def marginal(records: list[dict[str, Any]], metric: str, key: str, value: Any, policy: str):
    """The t-interval over units of the metric at ``key = value``, averaged over the other keys."""
    return unit_interval(records, metric, policy, key, value)


def plot_sweep(root: str | Path, metrics=DEFAULT_METRICS, out: str | Path | None = None) -> list[Path]:
    """Write ``<out>/<metric>.png`` and ``.pdf`` for each metric (default out: ``<root>/plots``); returns the paths."""
    store = SweepStore(root)
    man = store.manifest()
    unknown = [m for m in metrics if m not in SUMMARY_METRICS]
    if unknown:
        raise DesimError(f"--metric: unknown {', '.join(unknown)}; choose from {', '.join(SUMMARY_METRICS)}")
    records = store.records()
    if not records:
        raise DesimError(f"{str(root)!r} has no finished runs yet; run the sweep first")
    policies = list(dict.fromkeys(e["policy"] for e in man["plan"]))
    vary = [(k, v) for k, v in man["spec"].get("vary", {}).items()]
    out = Path(out) if out is not None else store.root / "plots"
    written = []
    for metric in metrics:
        label, scale = _LABELS.get(metric, (metric.replace("_", " "), 1.0))
        if vary:
            fig = _lines(records, metric, label, scale, policies, vary)
        else:
            fig = _bars(records, metric, label, scale, policies)
        n_seeds = len({r["seed"] for r in records})
        n_train = len({r["train_seed"] for r in records if r.get("train_seed") is not None})
        over = f"{n_seeds} seeds" + (f" (learned policies: {n_train} training seeds)" if n_train else "")
        fig.suptitle(f"{label}: mean over {over}, 95% t-interval")
        fig.tight_layout()
        written += save_figure(fig, out / metric)
    return written


def _lines(records, metric, label, scale, policies, vary):
    fig, axes = plt.subplots(1, len(vary), figsize=(5.2 * len(vary), 4), squeeze=False)
    for ax, (key, values) in zip(axes[0], vary, strict=True):
        xs = list(values) if _numeric(values) else list(range(len(values)))
        for policy in policies:
            pts = [(x, marginal(records, metric, key, v, policy)) for x, v in zip(xs, values, strict=True)]
            pts = [(x, iv) for x, iv in pts if iv is not None]
            if not pts:
                continue
            x = [p[0] for p in pts]
            mean = [p[1].mean * scale for p in pts]
            (line,) = ax.plot(x, mean, marker="o", label=policy)
            ax.fill_between(x, [p[1].low * scale for p in pts], [p[1].high * scale for p in pts],
                            color=line.get_color(), alpha=0.2)
        if not _numeric(values):
            ax.set_xticks(xs, [v if isinstance(v, str) else _key(v) for v in values], rotation=20)
        elif all(isinstance(v, int) for v in values) and len(values) <= 12:
            ax.set_xticks(xs)
        others = [k for k, _ in vary if k != key]
        ax.set_xlabel(key + (f"  (averaged over {', '.join(others)})" if others else ""))
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend()
    return fig


def _bars(records, metric, label, scale, policies):
    fig, ax = plt.subplots(figsize=(1.2 * len(policies) + 3, 4))
    ivs = [unit_interval(records, metric, policy) for policy in policies]
    names = [p for p, iv in zip(policies, ivs, strict=True) if iv is not None]
    ivs = [iv for iv in ivs if iv is not None]
    ax.bar(names, [iv.mean * scale for iv in ivs], yerr=[iv.half_width * scale for iv in ivs], capsize=4)
    ax.set_ylabel(label)
    ax.grid(axis="y", alpha=0.3)
    return fig
