"""Scenario presets, TOML sources and validation (every error at once, with its field path)."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from desim_uav.errors import DesimError, ScenarioError
from desim_uav.scenario import Scenario, dump_toml, load_scenario, preset, preset_names


def test_presets_exist_and_validate():
    assert {"paper", "physical", "dense", "bursty"} <= set(preset_names())
    for name in preset_names():
        assert isinstance(preset(name), Scenario)


def test_paper_preset_is_table_i():
    sc = preset("paper")
    assert (sc.grid.cells, sc.grid.spacing_m) == (11, 100.0)
    assert (sc.uav.height_m, sc.bs.height_m, sc.uav.speed_mps) == (100.0, 15.0, 25.0)
    assert (sc.uav.battery_j, sc.uav.battery_quanta, sc.aoi.a_max) == (10000.0, 200, 50)
    assert (sc.channel.bandwidth_hz, sc.channel.packet_bits) == (1e6, 5e6)
    assert (sc.channel.noise_dbm, sc.channel.g0_db) == (-100.0, 30.0)
    r = sc.rotor
    assert (r.blade_profile_power_w, r.induced_power_w, r.tip_speed_mps) == (99.66, 120.16, 120.0)
    assert (r.induced_velocity_mps, r.rotor_solidity, r.rotor_disc_area_m2) == (0.002, 0.0001, 0.5)
    assert (r.fuselage_drag_ratio, r.air_density_kg_m3) == (0.48, 1.225)
    assert (sc.reward.zeta1, sc.reward.zeta2) == (25.0, 500.0)


def test_frozen():
    sc = preset("paper")
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.seed = 3
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.uav.count = 3


def test_toml_base_and_overrides(tmp_path):
    f = tmp_path / "what_if.toml"
    f.write_text('base = "paper"\nseed = 7\n[uav]\ncount = 3\n[devices]\ncount = 20\n')
    sc = load_scenario(f)
    assert (sc.seed, sc.uav.count, sc.devices.count) == (7, 3, 20)
    assert sc.uav.battery_j == 10000.0  # everything else from the preset
    assert sc.name == "what_if"


def test_toml_base_other_preset(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text('base = "physical"\n[uav]\ncount = 1\n')
    sc = load_scenario(f)
    assert sc.rotor.induced_velocity_mps == 4.03 and sc.uav.count == 1


def test_dump_roundtrip(tmp_path):
    for name in preset_names():
        sc = preset(name)
        f = tmp_path / f"{name}.toml"
        f.write_text(dump_toml(sc))
        back = load_scenario(f)
        assert back == sc


@settings(max_examples=60, deadline=None)
@given(name=st.text(max_size=24), seed=st.integers(0, 2**31 - 1),
       zeta=st.tuples(st.floats(0, 1e6, allow_nan=False), st.floats(0, 1e6, allow_nan=False)),
       eps=st.lists(st.floats(1e-6, 1.0, allow_nan=False), min_size=3, max_size=3))
def test_dump_then_load_is_the_identity(name, seed, zeta, eps):
    """load(dump(x)) == x over names (newlines, quotes, control characters, any text) and values."""
    import dataclasses
    import tomllib

    sc = preset("paper").override({"reward.zeta1": zeta[0], "reward.zeta2": zeta[1], "events.eps_on": eps})
    sc = dataclasses.replace(sc, name=name, seed=seed)
    text = dump_toml(sc)
    assert load_scenario(tomllib.loads(text)) == sc


def test_override_python():
    sc = preset("paper").override({"devices.count": 30, "uav.count": 4})
    assert sc.devices.count == 30 and sc.uav.count == 4
    with pytest.raises(ScenarioError, match="devices.count"):
        preset("paper").override({"devices.count": 0})


def test_from_dict_defaults_are_paper():
    assert Scenario.from_dict({"name": "paper"}) == preset("paper")


def errors_of(changes: dict) -> list[str]:
    with pytest.raises(ScenarioError) as exc:
        preset("paper").override(changes)
    return exc.value.errors


@pytest.mark.parametrize(
    "changes, field, words",
    [
        ({"uav.colour": "red"}, "uav.colour", "unknown key"),
        ({"gird.cells": 11}, "gird", "did you mean 'grid'"),
        ({"uav.speed_mps": float("nan")}, "uav.speed_mps", "finite"),
        ({"uav.height_m": float("inf")}, "uav.height_m", "finite"),
        ({"events.eps_on": [0.1, 1.5, 0.3]}, "events.eps_on[1]", "[0, 1]"),
        ({"events.eps_on": [0.0, 0.2, 0.3], "events.eps_off": [0.0, 0.2, 0.1]}, "events.eps_on[0]", "both 0"),
        ({"events.eps_off": [0.1, 0.2]}, "events.eps_off", "events.count is 3"),
        ({"events.activation": [[0.5, 0.5, 0.5]] * 9}, "events.activation", "devices.count is 10"),
        ({"events.activation": [[0.5, 0.5]] * 10}, "events.activation[0]", "events.count is 3"),
        ({"events.activation": [[0.5, 0.5, -0.1]] + [[0.5] * 3] * 9}, "events.activation[0][2]", "[0, 1]"),
        ({"devices.positions": [[0, 0]] * 9 + [[600, 0]]}, "devices.positions[9]", "off the grid"),
        ({"devices.count": 0}, "devices.count", ">= 1"),
        ({"uav.count": -2}, "uav.count", ">= 1"),
        ({"events.count": 1.5}, "events.count", "whole number"),
        ({"grid.cells": 1}, "grid.cells", ">= 2"),
        ({"aoi.reset": "sometimes"}, "aoi.reset", "one of"),
        ({"events.activation": "spiky"}, "events.activation", "one of"),
        ({"uav.battery_j": 500.0}, "uav.battery_j", "trip home"),
        ({"sim.warmup": 5000}, "sim.warmup", "sim.slots"),
        ({"seed": -1}, "seed", ">= 0"),
    ],
)
def test_validation_rejects(changes, field, words):
    errs = errors_of(changes)
    assert any(e.startswith(field + ":") and words in e for e in errs), errs


def test_every_error_reported_at_once():
    errs = errors_of(
        {"devices.count": 0, "uav.speed_mps": float("nan"), "events.eps_on": [2.0, 0.1, 0.1], "aoi.a_max": 0}
    )
    fields = {e.split(":")[0] for e in errs}
    assert {"devices.count", "uav.speed_mps", "events.eps_on[0]", "aoi.a_max"} <= fields


def test_every_unknown_key_reported_at_once():
    errs = errors_of({"uav.colour": 1, "devices.shape": 2, "foo": 3})
    assert len(errs) == 3


def test_unknown_keys_and_bad_values_together_each_once_with_their_origin(tmp_path):
    """Two unknown keys, three bad values (one a wrong type): five errors in one run, none twice; a
    conflict with a value the file did not set names the base preset it came from."""
    f = tmp_path / "bad.toml"
    f.write_text('base = "paper"\ncolour = 3\n[uav]\ncount = 0\nspeed_mps = "fast"\nheigth_m = 3\n'
                 "[devices]\npositions = [[0, 0], [10, 10]]\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    errs = info.value.errors
    by_field = {e.split(":")[0]: e for e in errs}
    assert len(errs) == 5 and set(by_field) == {"colour", "uav.heigth_m", "uav.count", "uav.speed_mps",
                                                 "devices.positions"}, errs
    assert "did you mean 'height_m'" in by_field["uav.heigth_m"]
    assert by_field["uav.speed_mps"] == "uav.speed_mps: expected a number, got 'fast'"  # not also "must be > 0"
    assert by_field["devices.positions"].endswith("(devices.count from the base preset 'paper')")
    assert sum("base preset" in e for e in errs) == 1  # the file set the other values itself


def test_unknown_preset_and_missing_file(tmp_path):
    with pytest.raises(DesimError, match="unknown scenario"):
        load_scenario("nosuch")
    with pytest.raises(DesimError, match="does not exist"):
        load_scenario(tmp_path / "missing.toml")


def test_bad_toml(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[uav\ncount = 2\n")
    with pytest.raises(DesimError, match="not valid TOML"):
        load_scenario(f)
    f.write_text('base = "nosuch"\n')
    with pytest.raises(ScenarioError, match="base: unknown preset"):
        load_scenario(f)
