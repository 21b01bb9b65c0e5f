"""A timeout that fires before anything else scheduled at the same slot boundary."""

from __future__ import annotations

from simpy.core import Environment
from simpy.events import URGENT, Event


class BoundaryTimeout(Event):
    """Like :class:`simpy.Timeout`, but scheduled with URGENT priority.

    State changes that belong to a slot boundary (an event chain toggling, a
    UAV arriving at its depot or leaving it charged) use it, so that they are
    in place when the controller, woken by an ordinary timeout at the same
    instant, looks at the world for the next slot. Without it the order would
    depend on when each event happened to be scheduled.
    """

    def __init__(self, env: Environment, delay: int):
        if delay < 0:
            raise ValueError(f"negative delay {delay}")
        self.env = env
        self.callbacks = []
        self._value = None
        self._delay = delay
        self._ok = True
        env.schedule(self, URGENT, delay)
