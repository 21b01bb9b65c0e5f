"""Resumable parameter sweeps: spec -> plan of runs -> backend -> results store.

- :mod:`~analysis.sweep.spec`: the TOML spec, its validation and its Cartesian product;
- :mod:`~analysis.sweep.worker`: one run, the same computation as ``desim-uav simulate``;
- :mod:`~analysis.sweep.backends`: in the driver, a local process pool, or Ray tasks;
- :mod:`~analysis.sweep.runner`: the driver loop (resume, retries, Ctrl+C);
- :mod:`~analysis.sweep.store`: the folder of one sweep (manifest, run files, results.csv);
- :mod:`~analysis.sweep.plot`: each metric against each varied key.
"""

from __future__ import annotations

from analysis.sweep.runner import Outcome, Sweep, SweepInterrupted, open_sweep
from analysis.sweep.spec import RunSpec, SweepSpec, expand, load_spec
from analysis.sweep.store import SweepStore

__all__ = [
    "Outcome",
    "RunSpec",
    "Sweep",
    "SweepInterrupted",
    "SweepSpec",
    "SweepStore",
    "expand",
    "load_spec",
    "open_sweep",
]
