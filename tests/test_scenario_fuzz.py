"""Property-based fuzzing of scenario TOML files: the validator accepts a file or names its problems.

Random files mix known and unknown keys in known and unknown tables with values of every TOML type:
strings, booleans, small and huge whole numbers, floats with nan, inf and -inf, lists and nested
tables. A second strategy mutates a few keys of the paper preset toward the edges of their declared
ranges, so that files pass the range walk and reach the checks between fields, the memory budget and
the battery check. Whatever the file, loading it either returns a scenario or raises a
:class:`DesimError` whose every line is one problem, and ``desim-uav scenario validate`` exits 0 or 2
with one line per problem and no traceback. A small accepted scenario also builds its world and
simulates a few slots without any exception or floating-point warning.
"""

from __future__ import annotations

import contextlib
import io
import math
import warnings
from dataclasses import fields

import pytest

pytest.importorskip("hypothesis")

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from desim_cli.main import main  # noqa: E402
from desim_uav.errors import DesimError, ScenarioError  # noqa: E402
from desim_uav.scenario import SECTIONS, Scenario, load_scenario, preset  # noqa: E402
from desim_uav.scenario.toml_io import _toml_string  # noqa: E402

KNOWN = {sec: [f.name for f in fields(cls)] for sec, cls in SECTIONS.items()}
EXTREME_INTS = [0, -1, 1, 2, 2**15 - 1, 2**15, 2**31 - 1, 2**31, 2**63 - 1, 2**63, 2**64, 10**20, -(10**20),
                12345678901234567890, 10**300, 10**400]
EXTREME_FLOATS = [0.0, -0.0, 1e-300, 5e-324, 1e-9, 1e308, -1e308, 1.7976931348623157e308, math.nan, math.inf,
                  -math.inf, 0.5, 1.0, 1e15, 1e7, 1e-3]

scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-1000, max_value=1000),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.sampled_from(EXTREME_INTS),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(EXTREME_FLOATS),
    st.text(max_size=8),
    st.sampled_from(["paper", "uniform", "depots", "sparse", "lognormal", "fa", "lstm", "tau", "nW"]),
)
keys = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_.", min_size=1, max_size=10)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(keys, inner, max_size=3)),
    max_leaves=12,
)


def toml_value(v) -> str:
    """Any of the values above as TOML (tables inline, every key quoted)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_string(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def toml_text(data: dict) -> str:
    return "".join(f"{_toml_string(k)} = {toml_value(v)}\n" for k, v in data.items())


@st.composite
def wild_files(draw) -> dict:
    """Known and unknown tables holding known and unknown keys with values of any type."""
    data: dict = {}
    for sec in draw(st.lists(st.sampled_from(sorted(KNOWN)), max_size=5, unique=True)):
        table = {}
        for key in draw(st.lists(st.sampled_from(KNOWN[sec]), max_size=4, unique=True)):
            table[key] = draw(values)
        table.update(draw(st.dictionaries(keys, values, max_size=2)))
        data[sec] = table
    if draw(st.booleans()):
        data[draw(keys)] = draw(values)  # an unknown top-level key or table
    for top in ("name", "seed", "base"):
        if draw(st.integers(0, 3)) == 0:
            data[top] = draw(values)
    if draw(st.booleans()):
        data[draw(st.sampled_from(sorted(KNOWN)))] = draw(scalars)  # a section that is not a table
    return data


def _edges(default, bounds) -> list:
    lo, hi, _ = bounds if bounds else (None, None, None)
    out = [default, default * 10, default * 1000, -default]
    if lo is not None:
        out += [lo, hi]
        if isinstance(default, int):
            out += [lo - 1, hi + 1]
        else:
            out += [lo * (1 - 1e-12) if lo else -1e-300, hi * (1 + 1e-12)]
    return out


@st.composite
def near_files(draw) -> dict:
    """The paper preset with a few keys moved to the edges of their ranges, or to any value."""
    base = preset("paper").to_dict()
    base.pop("name")
    small = {"grid": {"cells": draw(st.integers(2, 9))}, "devices": {"count": draw(st.integers(1, 12))}}
    data = {sec: dict(small.get(sec, {})) for sec in KNOWN}
    for _ in range(draw(st.integers(1, 4))):
        sec = draw(st.sampled_from(sorted(KNOWN)))
        name = draw(st.sampled_from(KNOWN[sec]))
        f = next(f for f in fields(SECTIONS[sec]) if f.name == name)
        default = base[sec][f.name]
        rule = f.metadata.get("rule")
        bounds = (rule.lo, rule.hi, rule.why) if rule is not None and rule.kind in ("whole", "real") else None
        if isinstance(default, bool) or not isinstance(default, (int, float)):
            choices = list(rule.choices if rule is not None else ())
            if isinstance(default, list) and default and isinstance(default[0], float):
                choices.append([draw(st.sampled_from([0.0, 1e-12, 1e-9, 0.5, 1.0, math.nan, 2.0]))
                                for _ in default])
            value = draw(st.one_of(st.sampled_from(choices or [default]), values))
        else:
            value = draw(st.one_of(st.sampled_from(_edges(default, bounds)), st.sampled_from(EXTREME_INTS),
                                   st.sampled_from(EXTREME_FLOATS)))
        data[sec][f.name] = value
    if draw(st.booleans()):
        data["seed"] = draw(st.sampled_from([0, 7, 2**63 - 1, 2**63, -1, 1.5, True]))
    return {k: v for k, v in data.items() if v != {}}


def _check(tmp_path, data: dict) -> Scenario | None:
    """Load the file and run `scenario validate` on it: a scenario, or one line per problem, nothing else."""
    path = tmp_path / "fuzz.toml"
    path.write_text(toml_text(data), encoding="utf-8")
    sc, lines, listed = None, [], False
    try:
        sc = load_scenario(path)
    except ScenarioError as exc:
        lines, listed = exc.errors, True
        assert lines and all(line and "\n" not in line and ": " in line for line in lines), lines
    except DesimError as exc:
        lines = exc.lines()
        assert len(lines) == 1 and "\n" not in lines[0], lines
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["scenario", "validate", str(path)])
    assert "Traceback" not in err.getvalue()
    got = err.getvalue().splitlines()
    if sc is not None:
        assert rc == 0 and got == [], got
    elif listed:  # `scenario validate` lists the problems, each after the file's name, then counts them
        assert rc == 2 and got == [f"{path}: {line}" for line in lines] + [f"{path}: {len(lines)} error(s)"], got
    else:
        assert rc == 2 and got == [f"desim-uav: error: {lines[0]}"], got
    return sc


def _cheap(sc: Scenario) -> bool:
    return (sc.devices.count * sc.grid.cells**2 <= 20_000 and sc.events.count <= 6 and sc.uav.count <= 8
            and sc.observation.predictor not in ("lstm", "fa", "bayes"))


def _run_small(sc: Scenario) -> None:
    """A small accepted scenario builds its world and simulates a few slots without exception or warning."""
    from analysis import simulate
    from desim_uav.world import build_world

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        world = build_world(sc)
        world.tables  # noqa: B018 (the per-slot lookup tables)
        simulate(sc, "random", 5)


FUZZ = settings(max_examples=150, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@FUZZ
@given(data=wild_files())
def test_any_file_is_accepted_or_refused_in_one_line_per_problem(tmp_path, data):
    sc = _check(tmp_path, data)
    if sc is not None and _cheap(sc):
        _run_small(sc)


@FUZZ
@given(data=near_files())
def test_files_near_the_edges_of_the_ranges(tmp_path, data):
    sc = _check(tmp_path, data)
    if sc is not None and _cheap(sc):
        _run_small(sc)


def test_every_number_of_the_schema_declares_its_range():
    """The rule walk covers every number: a field without a whole or real ``metadata["rule"]`` would be
    unchecked."""
    for sec, cls in SECTIONS.items():
        for f in fields(cls):
            if isinstance(f.default, (int, float)) and not isinstance(f.default, bool):
                rule = f.metadata["rule"]
                assert rule.kind == ("whole" if isinstance(f.default, int) else "real"), f"{sec}.{f.name}"
                lo, hi, why = rule.lo, rule.hi, rule.why
                assert lo <= f.default <= hi and why, f"{sec}.{f.name}"
