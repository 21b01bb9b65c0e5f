"""Exceptions that carry a message a user can act on.

The CLI turns every :class:`DesimError` into a one-line message on stderr and
exit code 2, with no traceback.
"""

from __future__ import annotations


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
