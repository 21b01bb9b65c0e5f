"""Plotting helpers (matplotlib, Agg backend; nothing is shown on screen)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from desim_uav.atomic import atomic_path  # noqa: E402

BAR_METRICS = (
    ("ergodic_age", "ergodic age $A_e$ (slots)", 1.0),
    ("ergodic_power_w", "ergodic power $P_e$ (nW)", 1e9),
    ("accumulative_regret", "accumulative regret $R_c(T)$", 1.0),
)


def save_figure(fig, path: str | Path, formats=("png", "pdf")) -> list[Path]:
    """Save ``fig`` atomically under ``path`` with each suffix in ``formats``; close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for fmt in formats:
        target = path.with_suffix("." + fmt)
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format=fmt, dpi=130, bbox_inches="tight")
        written.append(target)
    plt.close(fig)
    return written


def compare_figure(results: list[dict[str, Any]], title: str = ""):
    """Top row: each policy's ergodic metrics with 95% CIs. Bottom row (Fig. 8 style, first
    replication): average age over time, accumulative regret, accumulative power."""
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    names = [r["policy"] for r in results]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (key, label, scale) in zip(axes[0], BAR_METRICS, strict=True):
        means = [r[key] * scale for r in results]
        err = [
            (r["ci95"][key]["half_width"] * scale if "ci95" in r else 0.0) for r in results
        ]
        ax.bar(names, means, yerr=err, capsize=4, color=colors[: len(names)])
        ax.set_title(label)
        ax.grid(axis="y", alpha=0.3)
    for i, r in enumerate(results):
        s = r.get("_series")
        if s is None:
            continue
        t = np.arange(1, len(s["avg_age"]) + 1)
        c = colors[i % len(colors)]
        axes[1, 0].plot(t, np.cumsum(s["avg_age"]) / t, color=c, label=r["policy"])
        axes[1, 1].plot(t, s["cum_regret"], color=c, label=r["policy"])
        axes[1, 2].plot(t, s["cum_power_w"] * 1e9, color=c, label=r["policy"])
    seed = next((r["replications"][0].get("seed") for r in results if r.get("replications")), None)
    which = "first replication" + ("" if seed is None else f", seed {seed}")
    for ax, lab in zip(
        axes[1],
        ("running mean of $\\bar A(t)$", "accumulative regret $R_c(t)$", "accumulative power (nW)"),
        strict=True,
    ):
        ax.set_xlabel(f"slot t ({which})")
        ax.set_title(lab)
        ax.grid(alpha=0.3)
    axes[1, 0].legend()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
