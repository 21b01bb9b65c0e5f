"""Scenario schema, presets, validation and TOML input/output."""

from __future__ import annotations

from desim_uav.scenario.presets import preset, preset_names
from desim_uav.scenario.schema import SECTIONS, Scenario
from desim_uav.scenario.toml_io import dump_toml, load_scenario, scenario_digest

__all__ = ["SECTIONS", "Scenario", "dump_toml", "load_scenario", "preset", "preset_names", "scenario_digest"]
