"""desim-uav: discrete-event simulation of UAV-assisted IoT data collection.

The model is the one of Eldeeb, Shehab and Alves, "Traffic Learning and
Proactive UAV Trajectory Planning for Data Uplink in Markovian IoT Models".
See ``docs/MODEL.md`` for every modelling choice.

Data flows one way: scenario -> world -> SimPy processes -> recorder ->
ergodic metrics (:mod:`desim_uav.metrics`). This package is the bottom layer:
it imports nothing from ``policies``, ``analysis``, ``paper_figures`` or the
``desim-uav`` command (``desim_cli``), and takes built objects (a world, a policy,
a predictor); scenario names, files and policy specs are resolved above it, in
:mod:`analysis.resolve` (import-linter contracts in ``setup.cfg``).
"""

from __future__ import annotations

__version__ = "0.3.0"

from desim_uav.errors import DesimError, PolicyError, ScenarioError
from desim_uav.scenario import Scenario, load_scenario, preset_names

__all__ = [
    "DesimError",
    "PolicyError",
    "Scenario",
    "ScenarioError",
    "__version__",
    "load_scenario",
    "preset_names",
]
