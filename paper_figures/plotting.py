"""Matplotlib pieces the figure scripts share (Agg backend, through :mod:`analysis.plots`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from analysis.figure_data import t_band
from analysis.plots import plt, save_figure

FORMATS = ("png", "pdf")


def band(ax, x, rows, label: str, color: str | None = None, scale: float = 1.0, floor: float | None = None,
         **kw) -> tuple[np.ndarray, np.ndarray]:
    """Plot the mean of ``rows`` (R, T) over replications with its 95% t-band; returns (mean, half).

    ``floor`` clips the drawn band from below (for a log axis); the returned values are not clipped.
    """
    mean, half = t_band(np.asarray(rows) * scale)
    ax.plot(x, mean, label=label, color=color, lw=1.6, **kw)
    if np.any(half > 0):
        low = mean - half if floor is None else np.maximum(mean - half, floor)
        ax.fill_between(x, low, mean + half, color=color, alpha=0.18, lw=0)
    return mean, half


def figure(width: float = 6.4, height: float = 4.2, ncols: int = 1):
    fig, axes = plt.subplots(1, ncols, figsize=(width, height), squeeze=False)
    return fig, list(axes[0])


def finish(fig, axes, path: Path, title: str, caption: str, legend: bool = True, legend_below: bool = False) -> list[Path]:
    """Grid, legend, a title and the profile caption under the axes; save PNG and PDF atomically."""
    for ax in axes:
        ax.grid(alpha=0.3)
        if legend and ax.get_legend_handles_labels()[0]:
            if legend_below:
                ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=4)
            else:
                ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=11)
    fig.text(0.5, -0.01, caption, ha="center", va="top", fontsize=7, wrap=True)
    fig.tight_layout()
    return save_figure(fig, path, FORMATS)
