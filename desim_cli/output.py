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


def fmt(value: float, scale: float = 1.0, sig: int = 4) -> str:
    """Fixed notation: whole numbers from 1000 on, ``sig`` significant digits below."""
    v = value * scale
    if isinstance(value, int) and scale == 1.0:
        return str(value)
    if abs(v) >= min(1000, 10**sig):
        return f"{v:.0f}"
    return f"{v:.{sig}g}"


def fmt_ci(result: dict[str, Any], key: str) -> str:
    _, _, scale = LABELS[key]
    s = fmt(result[key], scale)
    ci = result.get("ci95", {}).get(key)
    if ci:
        s += f" ± {fmt(ci['half_width'], scale, 2)}"
    return s


def fmt_paired(result: dict[str, Any], key: str) -> str:
    """``+1.23 [0.9, 1.5]``: the paired difference from the baseline with its 95% interval."""
    d = result.get("paired", {}).get(key)
    if not d:
        return "—"
    _, _, scale = LABELS[key]
    sign = "+" if d["mean"] >= 0 else ""
    return f"{sign}{fmt(d['mean'], scale, 3)} [{fmt(d['low'], scale, 3)}, {fmt(d['high'], scale, 3)}]"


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


SHORT = {
    "ergodic_age": "A_e (slots)",
    "ergodic_power_w": "P_e (nW)",
    "accumulative_regret": "R_c",
    "delivery_ratio": "delivered/active",
    "recharge_trips": "trips",
}


def print_comparison(results: list[dict[str, Any]], title: str) -> None:
    from rich.console import Console
    from rich.table import Table

    base = results[0]["policy"]
    over = " (a '+' family's: over its training seeds)" if any(r.get("per_training_seed") for r in results) else ""
    table = Table(
        title=title,
        caption=f"mean ± 95% CI half-width over replications{over}; Δ: paired per-seed difference from {base} [95% CI]",
    )
    table.add_column("policy", no_wrap=True)
    keys = tuple(SHORT)
    for k in keys:
        table.add_column(SHORT[k], justify="right", no_wrap=True)
    paired = ("ergodic_age", "accumulative_regret")
    for k in paired:
        table.add_column(f"Δ {SHORT[k].split(' ')[0]}", justify="right", no_wrap=True)
    for r in results:
        table.add_row(r["policy"], *[fmt_ci(r, k) for k in keys], *[fmt_paired(r, k) for k in paired])
    console = Console()
    Console(width=None if console.is_terminal else 200).print(table)
