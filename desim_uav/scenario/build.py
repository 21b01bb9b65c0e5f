"""Turning nested dicts (from TOML or Python) into a :class:`Scenario`.

Unknown keys and shape errors are gathered here; semantic errors are gathered
by :func:`~desim_uav.scenario.validate.validate_scenario`. Both end up in one
:class:`~desim_uav.errors.ScenarioError`, so every mistake is shown at once.
"""

from __future__ import annotations

import copy
import difflib
from dataclasses import fields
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


def scenario_from_dict(data: dict[str, Any], base: dict[str, Any] | None) -> Any:
    """Build and validate a scenario from ``data`` merged over ``base`` (a plain dict)."""
    from desim_uav.scenario.schema import SECTIONS, Scenario

    errors: list[str] = []
    merged = deep_merge(base or {}, data)
    merged.pop("base", None)
    kwargs: dict[str, Any] = {}
    known_top = list(TOP_LEVEL) + list(SECTIONS)
    for key, value in merged.items():
        if key in ("name", "seed"):
            kwargs[key] = value
            continue
        if key not in SECTIONS:
            errors.append(f"{key}: unknown key{_suggest(key, known_top)}")
            continue
        cls = SECTIONS[key]
        if not isinstance(value, dict):
            errors.append(f"{key}: expected a table of settings, got {value!r}")
            continue
        names = [f.name for f in fields(cls)]
        sec_kwargs = {}
        for k, v in value.items():
            if k not in names:
                errors.append(f"{key}.{k}: unknown key{_suggest(k, names)}")
            else:
                sec_kwargs[k] = _freeze(v)
        if not errors:
            kwargs[key] = cls(**sec_kwargs)
    if errors:
        raise ScenarioError(errors)
    return Scenario(**kwargs)
