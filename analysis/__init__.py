"""Replications with confidence intervals, analytic baselines, sweeps and plots.

``analysis`` imports ``desim_uav`` and ``policies``; only ``paper_figures`` and
the ``desim-uav`` command (``desim_cli``) import it. The layers are
import-linter contracts in ``setup.cfg`` (``make lint``, and a test).
The ergodic metrics themselves are :mod:`desim_uav.metrics`. Names and files
(scenarios, policy specs) become built objects in :mod:`analysis.resolve`;
:func:`simulate` runs one as the command line does.
"""

from __future__ import annotations

from analysis.confidence import ConfidenceInterval, t_interval
from analysis.resolve import simulate
from analysis.results import load_results

__all__ = ["ConfidenceInterval", "load_results", "simulate", "t_interval"]
