"""The hidden binary Markov events S_k(t) (Sec. II-B, eq. (State_Matrix))."""

from __future__ import annotations

from collections.abc import Callable, Generator

import numpy as np
from simpy.core import Environment

from desim_uav.processes.boundary import BoundaryTimeout


class EventChain:
    """One on/off Markov chain with P(off->on) = eps_on and P(on->off) = eps_off.

    It starts in its stationary distribution, pi = eps_on / (eps_on + eps_off),
    and instead of waking every slot it sleeps for the geometric holding time
    of its current state (mean 1/eps) and then toggles. Because the geometric
    law is memoryless this is the same chain, sampled exactly.

    ``on_toggle(k, state)`` is called at each toggle (at the slot boundary).
    """

    def __init__(
        self,
        env: Environment,
        k: int,
        eps_on: float,
        eps_off: float,
        rng: np.random.Generator,
        on_toggle: Callable[[int, bool], None],
    ):
        self.env = env
        self.k = k
        self.eps_on = float(eps_on)
        self.eps_off = float(eps_off)
        self.rng = rng
        self.on_toggle = on_toggle
        self.state = bool(rng.random() < self.eps_on / (self.eps_on + self.eps_off))
        self.toggles = 0
        self.process = env.process(self.run())

    def run(self) -> Generator:
        while True:
            eps = self.eps_off if self.state else self.eps_on
            if eps <= 0.0:  # absorbing state: the chain never leaves it
                return
            yield BoundaryTimeout(self.env, int(self.rng.geometric(eps)))
            self.state = not self.state
            self.toggles += 1
            self.on_toggle(self.k, self.state)
