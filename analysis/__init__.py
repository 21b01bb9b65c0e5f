"""Metrics from recorded runs, replications with confidence intervals, analytic baselines, plots.

``analysis`` imports ``desim_uav`` and ``policies``; neither imports it.
"""

from __future__ import annotations

from analysis.confidence import ConfidenceInterval, t_interval
from analysis.metrics import SUMMARY_METRICS, series, summarize

__all__ = ["SUMMARY_METRICS", "ConfidenceInterval", "series", "summarize", "t_interval"]
