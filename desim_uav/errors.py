"""Exceptions that carry a message a user can act on.

The CLI turns every :class:`DesimError` into a one-line message on stderr and
exit code 2, with no traceback.
"""

from __future__ import annotations

import math
from typing import Any


def show_value(value: Any, limit: int = 60) -> str:
    """``repr(value)`` for an error message, kept short: a whole number of more than 24 digits as its
    order of magnitude (``~1.235e+400``), any other text longer than ``limit`` characters cut."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 80:
        exp = math.log10(abs(value))
        return f"~{'-' if value < 0 else ''}{10 ** (exp - math.floor(exp)):.4g}e+{math.floor(exp)}"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class DesimError(Exception):
    """Base class for errors caused by user input (scenario, arguments, files)."""

    def lines(self) -> list[str]:
        """The message as one or more self-contained lines."""
        return [str(self)]


class ScenarioError(DesimError, ValueError):
    """A scenario failed validation.

    Parameters
    ----------
    errors
        Every problem found, each ``"field.path: what is wrong and what is expected"``.
    """

    def __init__(self, errors: list[str]):
        self.errors = list(errors)
        n = len(self.errors)
        head = f"{n} error{'s' if n != 1 else ''} in scenario"
        super().__init__(head + ":\n" + "\n".join(f"  {e}" for e in self.errors))

    def lines(self) -> list[str]:
        return list(self.errors)


class PolicyError(DesimError):
    """A policy returned an action the scenario's conflict rules reject."""
