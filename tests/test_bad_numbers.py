"""Overflowing, non-finite and oversized numbers in a scenario, a sweep spec or a `train --set`: exit 2 with
one line naming the field and its bound, never a traceback (docs/MODEL.md, "The range of every number")."""

from __future__ import annotations

import pytest

from desim_cli.main import main
from desim_uav.errors import ScenarioError
from desim_uav.scenario import load_scenario, preset

# (TOML text, the field the one error names, words of the message)
BAD = [
    ("[grid]\nspacing_m = 12345678901234567890\n", "grid.spacing_m", "must be <= 1e+07"),
    ("[channel]\nnoise_dbm = 12345678901234567890\n", "channel.noise_dbm", "must be <= 300"),
    ("[uav]\nheight_m = 1e308\n", "uav.height_m", "must be <= 1e+07"),
    ("[devices]\ncount = 100000000000000000000\n", "devices.count", "must be <= 2,147,483,647"),
    ("[uav]\nbattery_quanta = 99999999999999999999\n", "uav.battery_quanta", "must be <= 2,147,483,647"),
    ("[grid]\ncells = 100001\n", "grid.cells", "must be <= 32,767"),
    ("[devices]\ncount = 1000000\n", "devices.count", "over the 1 GiB limit of one table; at most 138651 devices"),
    ("[grid]\ncells = 20000\n", "grid.cells", "even with one device"),
    ("[uav]\nspeed_mps = inf\n", "uav.speed_mps", "must be finite"),
    ("[rotor]\ntip_speed_mps = nan\n", "rotor.tip_speed_mps", "must be finite"),
    ("[channel]\ng0_db = -inf\n", "channel.g0_db", "must be finite"),
    ("[rotor]\ninduced_velocity_mps = 1e-300\n", "rotor.induced_velocity_mps", "must be >= 1e-06"),
    ("[grid]\ncells = true\n", "grid.cells", "expected a whole number, got True"),
    ("[uav]\nheight_m = false\n", "uav.height_m", "expected a number, got False"),
    ("[reward]\nregret_per_device = 1\n", "reward.regret_per_device", "must be true or false"),
    ("[reward]\nzeta1 = 1e300\n", "reward.zeta1", "must be <= 1e+12"),
    ("[channel]\npacket_bits = 1e15\n", "channel.packet_bits", "bits per Hz"),
    ("[events]\neps_on = [nan, 0.04, 0.04]\n", "events.eps_on[0]", "must be finite"),
    ("[devices]\ncount = 1\npositions = [[99999999999999999999, 0]]\n", "devices.positions[0]", "off the grid"),
    ("seed = 99999999999999999999\n", "seed", "2^63 - 1"),
    ("name = 5\n", "name", "expected a string"),
    ("[sim]\nslots = 2147483647\n", "sim.slots", "at most 7456483 slots with uav.count = 2"),
    ("[aoi]\na_max = 4294967296\n", "aoi.a_max", "must be <= 2,147,483,647"),
    ("[events]\nholding = \"lognormal\"\neps_on = [1e-12, 0.04, 0.04]\n", "events.eps_on[0]", "<= 1e+09 slots"),
    ("[events]\ncount = 24\neps_on = [" + ", ".join(["0.04"] * 24) + "]\neps_off = [" + ", ".join(["0.0625"] * 24)
     + "]\n[observation]\npredictor = \"fa\"\n", "events.count", "2^24 joint states"),
    ("[observation]\npredictor = \"lstm\"\nlstm_train_slots = 100000000\n", "observation.lstm_train_slots",
     "at most 2236962 slots"),
]
PAPER = 'base = "paper"\n'
IDS = [f"{field}={text.splitlines()[-1][:30]}" for text, field, _ in BAD]


def _stderr_lines(capsys) -> list[str]:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return [ln for ln in err.splitlines() if ln.strip()]


@pytest.mark.parametrize("text, field, words", BAD, ids=IDS)
def test_simulate_refuses_in_one_line(tmp_path, capsys, text, field, words):
    f = tmp_path / "bad.toml"
    f.write_text(PAPER + text)
    assert main(["simulate", "-s", str(f), "-p", "random", "--slots", "50"]) == 2
    lines = _stderr_lines(capsys)
    assert len(lines) == 1 and lines[0].startswith(f"desim-uav: error: {field}: "), lines
    assert words in lines[0], lines


@pytest.mark.parametrize("text, field, words", BAD, ids=IDS)
def test_scenario_validate_refuses_in_one_line(tmp_path, capsys, text, field, words):
    """`scenario validate` lists each problem after the file's name, then the count: here one problem."""
    f = tmp_path / "bad.toml"
    f.write_text(PAPER + text)
    assert main(["scenario", "validate", str(f)]) == 2
    lines = _stderr_lines(capsys)
    assert lines[1:] == [f"{f}: 1 error(s)"], lines
    assert lines[0].startswith(f"{f}: {field}: ") and words in lines[0], lines


def test_a_number_python_cannot_read_is_one_line(tmp_path, capsys):
    f = tmp_path / "digits.toml"
    f.write_text("[uav]\ncount = " + "9" * 5000 + "\n")
    assert main(["simulate", "-s", str(f), "-p", "random", "--slots", "50"]) == 2
    assert _stderr_lines(capsys) == [f"desim-uav: error: {f}: a number has more digits than Python reads "
                                     "(4300); write a smaller one"]


def test_a_horizon_over_the_record_bound_is_one_line(capsys):
    assert main(["simulate", "-s", "paper", "-p", "random", "--slots", "99999999999999999999"]) == 2
    lines = _stderr_lines(capsys)
    assert len(lines) == 1 and lines[0].startswith("desim-uav: error: slots: a run of 99999999999999999999 slots")


def test_every_bad_number_of_one_file_is_reported():
    with pytest.raises(ScenarioError) as info:
        load_scenario({"grid": {"spacing_m": 12345678901234567890, "cells": 100001},
                       "channel": {"noise_dbm": float("nan")}, "uav": {"height_m": 1e308, "count": True},
                       "devices": {"count": 100000000000000000000}, "seed": -(10**30)})
    assert {e.split(":")[0] for e in info.value.errors} == {
        "grid.spacing_m", "grid.cells", "channel.noise_dbm", "uav.height_m", "uav.count", "devices.count", "seed"}
    assert all("\n" not in e and len(e) < 200 for e in info.value.errors), info.value.errors


def test_the_bounds_themselves_are_accepted():
    sc = preset("paper").override({"uav.battery_quanta": 2**31 - 1, "uav.battery_j": 1e15, "grid.spacing_m": 1e7,
                                   "uav.height_m": 1e-3, "reward.zeta1": 1e12, "seed": 2**63 - 1, "aoi.a_max": 2**31 - 1})
    assert sc.uav.battery_quanta == 2**31 - 1


def test_predictor_tables_are_bounded_whoever_names_the_predictor(tmp_path, capsys):
    """K = 24 with the scenario's default predictor (the fa) refuses; with the stationary one it validates, and
    `greedy` (fed the fa) refuses in one line."""
    f = tmp_path / "k24.toml"
    events = ("[events]\ncount = 24\neps_on = [" + ", ".join(["0.04"] * 24) + "]\neps_off = ["
              + ", ".join(["0.0625"] * 24) + "]\n")
    f.write_text(PAPER + events)
    assert main(["scenario", "validate", str(f)]) == 2
    assert "events.count: 24 events have 2^24 joint states" in capsys.readouterr().err
    f.write_text(PAPER + events + '[observation]\npredictor = "stationary"\n')
    assert main(["scenario", "validate", str(f)]) == 0
    capsys.readouterr()
    assert main(["simulate", "-s", str(f), "-p", "greedy", "--slots", "50"]) == 2
    lines = _stderr_lines(capsys)
    assert len(lines) == 1 and lines[0].startswith("desim-uav: error: events.count: 24 events"), lines


SPEC = """scenario = "paper"
policies = ["random"]
seeds = [0]
slots = {slots}
[vary]
"{key}" = [{values}]
"""


@pytest.mark.parametrize(
    "slots, key, values, words",
    [
        (50, "grid.spacing_m", "100.0, 12345678901234567890",
         "vary {grid.spacing_m = 12345678901234567890}: grid.spacing_m: must be <= 1e+07"),
        (50, "devices.count", "10, 100000000000000000000", "vary {devices.count = 100000000000000000000}: devices.count"),
        (50, "uav.height_m", "100.0, inf", 'vary."uav.height_m": values must be finite numbers'),
        (50, "channel.noise_dbm", "-100.0, nan", 'vary."channel.noise_dbm": values must be finite numbers'),
        (99999999999999999999, "uav.count", "1, 2", "slots: must be <= 2,147,483,647 (a run's length)"),
        (50_000_000, "uav.count", "1, 2", "slots: a run of 50000000 slots with 2 UAVs records about"),
    ],
)
def test_sweep_spec_refuses_in_one_line(tmp_path, capsys, slots, key, values, words):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.format(slots=slots, key=key, values=values))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    lines = _stderr_lines(capsys)
    assert len(lines) == 1 and lines[0].startswith("desim-uav: error: ") and words in lines[0], lines
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "setting, words",
    [
        ("update.learning_rate=NaN", "update.learning_rate: must be finite, got nan"),
        ("update.gamma=Infinity", "update.gamma: must be finite, got inf"),
        ("update.reward_scale=1e999", "update.reward_scale: must be finite, got inf"),
        ("update.shaping=-Infinity", "update.shaping: must be finite, got -inf"),
        ("update.learning_rate=abc", "update.learning_rate: expected a number, got 'abc'"),
        ("update.gamma=99999999999999999999", "update.gamma: must be <= 1 (a discount factor), got 99999999999999999999"),
        ("update.buffer_size=99999999999999999999", "update.buffer_size: must be <= 10,000,000"),
        ("update.batch_size=true", "update.batch_size: expected a whole number, got True"),
        # the default recipe's network is the per-device one: the MLP's layer sizes come with its kind
        (("network.kind=mlp", "network.hidden=64,99999999999999999999"),
         "network.hidden: expected layer sizes >= 1 and <= 4,096"),
        ("network.width=1e999", "network.width: expected a whole number, got inf"),
        ("seed=99999999999999999999", "seed: must be <= 9,223,372,036,854,775,807"),
        ("horizon=" + "9" * 5000, "horizon: expected a whole number, got '9999"),
    ],
)
def test_train_set_refuses_in_one_line(tmp_path, capsys, setting, words):
    pytest.importorskip("torch")
    run = tmp_path / "run"
    sets = [a for s in ((setting,) if isinstance(setting, str) else setting) for a in ("--set", s)]
    argv = ["train", "-s", "paper", "--steps", "10", "--no-progress", *sets, "--out", str(run)]
    assert main(argv) == 2
    lines = _stderr_lines(capsys)
    assert len(lines) == 1 and lines[0].startswith("desim-uav: error: ") and words in lines[0], lines
    assert not run.exists()
