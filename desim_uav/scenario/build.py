"""Turning nested dicts (from TOML or Python) into a :class:`Scenario`.

Unknown keys and shape errors are gathered here; semantic errors are gathered
by :func:`~desim_uav.scenario.validate.validate_scenario` on the known keys in
the same pass. Both end up in one :class:`~desim_uav.errors.ScenarioError`, so
every mistake is shown at once, and a problem that involves a value inherited
from the base preset says so.

The scenario class is passed in (``cls``) and its sections are read from its
dataclass fields, so this module does not import the schema.
"""

from __future__ import annotations

import copy
import difflib
import re
from dataclasses import MISSING, fields
from typing import Any

from desim_uav.errors import ScenarioError

TOP_LEVEL = ("name", "seed", "base")


def _suggest(key: str, known: list[str]) -> str:
    close = difflib.get_close_matches(key, known, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _freeze(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(_freeze(v) for v in value)
    return value


def deep_merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``base`` updated by ``over``; nested tables merge, every other value replaces."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def apply_dotted(data: dict[str, Any], changes: dict[str, Any]) -> None:
    """Set ``changes`` such as ``{"devices.count": 20}`` inside nested ``data`` in place.

    Changing ``devices.count`` or ``events.count`` alone keeps working when the
    dependent lists were generated: see :func:`_resize_dependents`.
    """
    for dotted, value in changes.items():
        parts = dotted.split(".")
        node = data
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ScenarioError([f"{dotted}: {p!r} is not a table"])
        node[parts[-1]] = copy.deepcopy(value)


def sections_of(cls: type) -> dict[str, type]:
    """Section name -> section dataclass of a scenario class (its fields with a default factory)."""
    return {f.name: f.default_factory for f in fields(cls) if f.default_factory is not MISSING}


def scenario_from_dict(data: dict[str, Any], base: dict[str, Any] | None, cls: type,
                       base_name: str | None = None) -> Any:
    """Build and validate a ``cls`` scenario from ``data`` merged over ``base`` (a plain dict,
    the preset ``base_name``). Every problem is raised at once in one :class:`ScenarioError`."""
    sections = sections_of(cls)
    errors: list[str] = []
    merged = deep_merge(base or {}, data)
    merged.pop("base", None)
    kwargs: dict[str, Any] = {}
    known_top = list(TOP_LEVEL) + list(sections)
    for key, value in merged.items():
        if key in ("name", "seed"):
            kwargs[key] = value
            continue
        if key not in sections:
            errors.append(f"{key}: unknown key{_suggest(key, known_top)}")
            continue
        sec_cls = sections[key]
        if not isinstance(value, dict):
            errors.append(f"{key}: expected a table of settings, got {value!r}")
            continue
        names = [f.name for f in fields(sec_cls)]
        sec_kwargs = {}
        for k, v in value.items():
            if k not in names:
                errors.append(f"{key}.{k}: unknown key{_suggest(k, names)}")
            else:
                sec_kwargs[k] = _freeze(v)
        kwargs[key] = sec_cls(**sec_kwargs)
    try:
        sc = cls(**kwargs)
    except ScenarioError as exc:  # the values' problems, beside the keys' above
        errors += exc.errors
    if errors:
        raise ScenarioError(errors if base is None else _with_provenance(errors, data, sections, base_name))
    return sc


_FIELD = re.compile(r"\b([a-z_]+\.[a-z_0-9]+)\b")


def _given(data: dict[str, Any], dotted: str) -> bool:
    node: Any = data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def _with_provenance(errors: list[str], data: dict[str, Any], sections: dict[str, type],
                     base_name: str | None) -> list[str]:
    """Each error that names a field the user did not set says that its value is the base preset's."""
    where = f"base preset {base_name!r}" if base_name else "base preset"
    known = {f"{sec}.{f.name}" for sec, sec_cls in sections.items() for f in fields(sec_cls)}
    out = []
    for e in errors:
        inherited = [f for f in dict.fromkeys(_FIELD.findall(e)) if f in known and not _given(data, f)]
        out.append(e + (f" ({', '.join(inherited)} from the {where})" if inherited else ""))
    return out
