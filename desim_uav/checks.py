"""One declarative validator: every field of a frozen dataclass declares its rule once, in its metadata.

A rule (:class:`Rule`) says what a value must be: a whole number or a real one in a range (closed or
open at either end, with the reason for the bounds), a flag, one of some choices, or a list of layer
sizes. :func:`walk` checks every field of a dataclass (and of the dataclasses inside it) against its
rule and reports every problem at once, each as ``"path.field: problem, got VALUE"``, one per field.
What relates fields to each other (the scenario's positions, memory and battery; a sweep's seeds and
slots) is checked afterwards on a :class:`Report`, with the same wording, and only on fields that passed.

Used by the scenario (:mod:`desim_uav.scenario.validate`), the LSTM predictor's settings, the DQN's
option groups (:mod:`policies.dqn.config`) and sweep specs (:mod:`analysis.sweep.spec`). Non-finite and
overflowing numbers are caught here: a real number must be finite, and every range has finite bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, is_dataclass
from numbers import Real
from typing import Any

from desim_uav.errors import show_value


@dataclass(frozen=True)
class Rule:
    """What a field's value must be; ``kind`` is ``whole``, ``real``, ``probability``, ``flag``, ``choice``
    or ``sizes``."""

    kind: str
    lo: float = -math.inf
    hi: float = math.inf
    why: str = ""
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()
    most: int = 0
    """``sizes``: the most entries"""


PROBABILITY = Rule("probability", 0.0, 1.0)
#: the largest seed: seeds are 64-bit integers (numpy's and torch's)
MAX_SEED = 2**63 - 1
#: a seed
SEED = Rule("whole", 0, MAX_SEED, "seeds are 64-bit integers")


def whole(lo: int, hi: int, why: str = "") -> dict[str, Rule]:
    """A whole number in [lo, hi] (a field's metadata)."""
    return {"rule": Rule("whole", lo, hi, why)}


def real(lo: float, hi: float, why: str = "", *, lo_open: bool = False, hi_open: bool = False) -> dict[str, Rule]:
    """A finite number in [lo, hi], or (lo, ...] / [..., hi) when open at that end."""
    return {"rule": Rule("real", lo, hi, why, lo_open, hi_open)}


def probability() -> dict[str, Rule]:
    """A finite number in [0, 1]."""
    return {"rule": PROBABILITY}


def flag() -> dict[str, Rule]:
    return {"rule": Rule("flag")}


def choice(*options: Any) -> dict[str, Rule]:
    return {"rule": Rule("choice", choices=tuple(options))}


def sizes(lo: int, hi: int, most: int) -> dict[str, Rule]:
    """A non-empty list of at most ``most`` whole numbers in [lo, hi] (layer sizes)."""
    return {"rule": Rule("sizes", lo, hi, most=most)}


def is_whole(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def is_number(x: Any) -> bool:
    return isinstance(x, Real) and not isinstance(x, bool)


def _num(x: float) -> str:
    return f"{x:,}" if isinstance(x, int) else f"{x:g}"


def problem(rule: Rule, x: Any) -> str | None:
    """What is wrong with ``x`` under ``rule`` (no field path), else None."""
    if rule.kind == "flag":
        return None if isinstance(x, bool) else f"must be true or false, got {show_value(x)}"
    if rule.kind == "choice":
        if x in rule.choices and not isinstance(x, bool):
            return None
        return f"must be one of {', '.join(repr(c) for c in rule.choices)}, got {show_value(x)}"
    if rule.kind == "sizes":
        if (isinstance(x, (list, tuple)) and 1 <= len(x) <= rule.most
                and all(is_whole(v) and rule.lo <= v <= rule.hi for v in x)):
            return None
        return (f"expected layer sizes >= {_num(rule.lo)} and <= {_num(rule.hi)} (at most {rule.most} layers), "
                f"got {show_value(x)}")
    whole_kind = rule.kind == "whole"
    if whole_kind and not is_whole(x):
        return f"expected a whole number, got {show_value(x)}"
    if not whole_kind:
        if not is_number(x):
            return f"expected a number, got {show_value(x)}"
        if not isinstance(x, int) and not math.isfinite(float(x)):  # an int of any size is finite
            return f"must be finite, got {x!r}"
    if rule.kind == "probability":
        return None if 0.0 <= x <= 1.0 else f"is a probability and must lie in [0, 1], got {show_value(x)}"
    why = f" ({rule.why})" if rule.why else ""
    lo, hi = rule.lo, rule.hi
    if x < lo or (rule.lo_open and x == lo):
        if rule.lo_open or (lo > 0 and x <= 0 and not whole_kind):
            return f"must be > {_num(lo if rule.lo_open else 0)}{why if rule.lo_open else ''}, got {show_value(x)}"
        return f"must be >= {_num(lo)}{'' if whole_kind else why}, got {show_value(x)}"  # a count's floor: no why
    if x > hi or (rule.hi_open and x == hi):
        return f"must be {'<' if rule.hi_open else '<='} {_num(hi)}{why}, got {show_value(x)}"
    return None


class Report:
    """Every problem found, in order, at most one per field path (a wrong type is not reported again by a
    relation that reads the field)."""

    def __init__(self) -> None:
        self.errors: list[str] = []
        self.ok: dict[str, bool] = {}
        self._paths: set[str] = set()

    def err(self, path: str, msg: str) -> None:
        if path not in self._paths:
            self._paths.add(path)
            self.errors.append(f"{path}: {msg}")
        self.ok[path] = False

    def check(self, path: str, rule: Rule, x: Any) -> bool:
        """Check ``x`` against ``rule``; records the problem and returns whether it passed."""
        msg = problem(rule, x)
        if msg:
            self.err(path, msg)
        else:
            self.ok.setdefault(path, True)
        return msg is None

    def check_list(self, path: str, rule: Rule, x: Any, what: str) -> bool:
        """``x`` is a non-empty list of distinct values (``what``), each passing ``rule``; problems are
        reported per entry (``path[i]``)."""
        if not isinstance(x, list) or not x:
            self.err(path, f"expected a non-empty list of {what}, got {show_value(x)}")
            return False
        good = all([self.check(f"{path}[{i}]", rule, v) for i, v in enumerate(x)])
        if good and len(set(x)) != len(x):
            self.err(path, f"{show_value(x)} repeats a value; list each once")
            return False
        if good:
            self.ok[path] = True
        return good

    def good(self, *paths: str) -> bool:
        """Whether every one of ``paths`` was checked and passed."""
        return all(self.ok.get(p, False) for p in paths)


def walk(obj: Any, path: str = "", report: Report | None = None, nested: bool = True) -> Report:
    """Check every field of the dataclass ``obj`` that declares a rule, and (``nested``) the dataclasses
    inside it."""
    report = Report() if report is None else report
    for f in fields(obj):
        value = getattr(obj, f.name)
        where = f"{path}.{f.name}" if path else f.name
        rule = f.metadata.get("rule")
        if rule is not None:
            report.check(where, rule, value)
        elif nested and is_dataclass(value) and not isinstance(value, type):
            walk(value, where, report)
    return report
