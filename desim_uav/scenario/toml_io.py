"""Reading scenario TOML files (with ``base = "<preset>"``) and writing resolved scenarios."""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

from desim_uav.errors import DesimError, ScenarioError
from desim_uav.scenario.build import scenario_from_dict
from desim_uav.scenario.presets import preset, preset_dict, preset_names
from desim_uav.scenario.schema import SECTIONS, Scenario


def load_scenario(source: Any) -> Any:
    """A scenario from a preset name, a ``.toml`` path, a dict or a Scenario.

    A TOML file may begin with ``base = "paper"`` (any preset); every key it
    sets overrides the preset, every other key comes from the preset.
    """
    if isinstance(source, Scenario):
        return source
    if isinstance(source, dict):
        return scenario_from_dict(source, None, Scenario)
    text = str(source)
    path = Path(text)
    if text in preset_names():
        return preset(text)
    if path.suffix.lower() != ".toml" and not path.exists():
        raise DesimError(
            f"unknown scenario {text!r}: not a preset ({', '.join(preset_names())}) "
            "and not a .toml file"
        )
    return load_toml(path)


def load_toml(path: Path) -> Any:
    if not path.exists():
        raise DesimError(f"scenario file {str(path)!r} does not exist; check the path")
    if path.is_dir():
        raise DesimError(f"scenario {str(path)!r} is a folder; give a .toml file or a preset "
                         f"({', '.join(preset_names())})")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise DesimError(f"{path}: not valid TOML ({exc}); fix the syntax") from None
    except UnicodeDecodeError:
        raise DesimError(f"{path}: not a UTF-8 text file; give a TOML scenario") from None
    except ValueError:  # Python refuses to read a whole number of more than 4300 digits
        raise DesimError(f"{path}: a number has more digits than Python reads (4300); write a smaller one") from None
    no_base = _no_base(data)
    base_name = data.get("base", "paper")
    if not isinstance(base_name, str):
        raise ScenarioError([f"base: expected a preset name, got {base_name!r}"])
    if base_name not in preset_names():
        raise ScenarioError(
            [f"base: unknown preset {base_name!r}; choose one of {', '.join(preset_names())}"]
        )
    data.setdefault("name", path.stem)
    try:
        sc = scenario_from_dict(data, preset_dict(base_name), Scenario, base_name)
    except ScenarioError as exc:  # every problem at once, the missing base first
        raise ScenarioError(no_base + exc.errors) from None
    if no_base:
        raise ScenarioError(no_base)
    return sc


def _no_base(data: dict[str, Any]) -> list[str]:
    """The error of a file without ``base`` that leaves some key unset (a file that sets every key needs none)."""
    if "base" in data:
        return []
    unset = [f"{sec}.{f.name}" for sec, cls in SECTIONS.items() for f in fields(cls)
             if not isinstance(data.get(sec), dict) or f.name not in data[sec]]
    if not unset:
        return []
    return [f"base: not given, and {len(unset)} keys are unset ({unset[0]}, ...); add base = \"paper\" (or another "
            f"preset: {', '.join(preset_names())}) at the top, or set every key (`desim-uav scenario show paper` "
            "prints them all)"]


def _toml_value(v: Any) -> str:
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
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


_ESCAPES = {"\\": "\\\\", '"': '\\"', "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def _toml_string(text: str) -> str:
    """A TOML basic string: backslash, quote and every control character escaped (TOML 1.0, "String")."""
    out = []
    for ch in text:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def dump_toml(sc: Any, with_docs: bool = True) -> str:
    """The fully resolved scenario as TOML that :func:`load_scenario` reads back identically."""
    from dataclasses import fields

    lines = [f"name = {_toml_value(sc.name)}", f"seed = {sc.seed}", ""]
    for sec in SECTIONS:
        obj = getattr(sc, sec)
        lines.append(f"[{sec}]")
        for f in fields(obj):
            val = _toml_value(getattr(obj, f.name))
            doc = f.metadata.get("doc", "")
            sym = f.metadata.get("paper", "")
            comment = f"  # {doc}" + (f" [{sym}]" if sym else "") if with_docs and doc else ""
            lines.append(f"{f.name} = {val}{comment}")
        lines.append("")
    return "\n".join(lines)


#: what :func:`scenario_digest` leaves out: the name, the run's length and the predictor's name (checked on its own)
NOT_DIGESTED = ("sim.slots", "sim.warmup", "observation.predictor")


def scenario_digest(sc: Any) -> str:
    """16 hex digits of sha256 over the scenario a model acts on: every key but :data:`NOT_DIGESTED` and the name."""
    data = load_scenario(sc).to_dict()
    data.pop("name")
    for key in NOT_DIGESTED:
        sec, name = key.split(".")
        data[sec].pop(name)
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]
