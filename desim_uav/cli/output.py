"""Printing results: JSON (deterministic bytes) or rich tables."""

from __future__ import annotations

import json
import math
import sys
from typing import Any

LABELS = {
    "ergodic_age": ("ergodic age A_e", "slots", 1.0),
    "ergodic_power_w": ("ergodic power P_e", "nW", 1e9),
    "accumulative_regret": ("accumulative regret R_c", "", 1.0),
    "mean_reward": ("mean reward r(T)", "", 1.0),
    "deliveries": ("deliveries", "", 1.0),
    "delivery_ratio": ("delivered / active", "", 1.0),
    "recharge_trips": ("recharge trips", "", 1.0),
    "energy_j": ("UAV energy", "kJ", 1e-3),
}


def _clean(obj: Any) -> Any:
    """Drop private keys (series) and make floats JSON-safe."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if hasattr(obj, "item"):
        return obj.item()
    return obj


def print_json(obj: Any) -> None:
    sys.stdout.write(json.dumps(_clean(obj), indent=2, sort_keys=True) + "\n")


def fmt(value: float, scale: float = 1.0) -> str:
    v = value * scale
    if isinstance(value, int) and scale == 1.0:
        return str(value)
    return f"{v:.4g}"


def fmt_ci(result: dict[str, Any], key: str) -> str:
    _, _, scale = LABELS[key]
    s = fmt(result[key], scale)
    ci = result.get("ci95", {}).get(key)
    if ci:
        s += f" ± {ci['half_width'] * scale:.2g}"
    return s


def print_summary(result: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    reps = result.get("n_replications", 1)
    title = f"{result['policy']} on {result['scenario']}: {result['slots']} slots, seed {result['seed']}"
    if reps > 1:
        title += f", {reps} replications (mean ± 95% CI half-width)"
    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for key, (label, unit, _) in LABELS.items():
        table.add_row(label, fmt_ci(result, key), unit)
    Console().print(table)


def print_comparison(results: list[dict[str, Any]], title: str) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    table.add_column("policy")
    keys = ("ergodic_age", "ergodic_power_w", "accumulative_regret", "mean_reward", "delivery_ratio", "recharge_trips")
    for k in keys:
        label, unit, _ = LABELS[k]
        table.add_column(f"{label}" + (f" ({unit})" if unit else ""), justify="right")
    for r in results:
        table.add_row(r["policy"], *[fmt_ci(r, k) for k in keys])
    Console(width=max(120, Console().width)).print(table)
