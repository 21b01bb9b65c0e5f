"""The hidden binary events S_k(t) (Sec. II-B, eq. (State_Matrix)), Markov or with other holding laws."""

from __future__ import annotations

from collections.abc import Callable, Generator

import numpy as np
from simpy.core import Environment

from desim_uav.model.holding import GEOMETRIC, HOLDING_LAWS, alternating_periods
from desim_uav.processes.boundary import BoundaryTimeout


class EventChain:
    """One on/off Markov chain with P(off->on) = eps_on and P(on->off) = eps_off.

    It starts in its stationary distribution, pi = eps_on / (eps_on + eps_off),
    and instead of waking every slot it sleeps for the geometric holding time
    of its current state (mean 1/eps) and then toggles. Because the geometric
    law is memoryless this is the same chain, sampled exactly.

    The states alternate, so the parameters of the successive holding times
    are known in advance (eps of the current state, then of the other, ...).
    The holding times are therefore drawn ``BLOCK`` at a time with an
    alternating parameter vector: numpy draws an array element by element
    from the same bit generator, so the times are exactly those of one scalar
    draw per toggle.

    ``holding`` (``events.holding``) swaps the geometric law for another of
    the same means (:mod:`desim_uav.model.holding`; ``holding_cv`` is read by
    ``"lognormal"`` only). The chain is then a stationary alternating renewal
    process: on with probability pi, its first period the equilibrium residual
    of the current state's law, the later ones fresh draws, ``BLOCK`` at a
    time. The default ``"geometric"`` runs the code above, draw for draw.

    ``on_toggle(k, state)`` is called at each toggle (at the slot boundary).
    """

    BLOCK = 64

    def __init__(
        self,
        env: Environment,
        k: int,
        eps_on: float,
        eps_off: float,
        rng: np.random.Generator,
        on_toggle: Callable[[int, bool], None],
        *,
        holding: str = GEOMETRIC,
        holding_cv: float = 0.5,
    ):
        self.env = env
        self.k = k
        self.eps_on = float(eps_on)
        self.eps_off = float(eps_off)
        self.rng = rng
        self.on_toggle = on_toggle
        if holding not in HOLDING_LAWS:
            raise ValueError(f"unknown holding law {holding!r}; choose one of {', '.join(HOLDING_LAWS)}")
        if holding != GEOMETRIC and not (self.eps_on > 0.0 and self.eps_off > 0.0):
            raise ValueError(f"holding = {holding!r} needs eps_on and eps_off > 0, got {eps_on}, {eps_off}")
        self.holding = holding
        self.holding_cv = float(holding_cv)
        self.state = bool(rng.random() < self.eps_on / (self.eps_on + self.eps_off))
        self._periods = None  # non-geometric laws: the path's blocks of periods
        if holding != GEOMETRIC:
            self._periods = alternating_periods(holding, self.state, 1.0 / self.eps_off, 1.0 / self.eps_on,
                                                self.holding_cv, rng, self.BLOCK)
        self.toggles = 0
        self.process = env.process(self.run())

    def _holding_times(self) -> list[int]:
        """The next holding times, starting with that of the current state."""
        if self._periods is not None:
            return next(self._periods)
        here = self.eps_off if self.state else self.eps_on
        there = self.eps_on if self.state else self.eps_off
        if there <= 0.0:  # the next state is absorbing: one holding time is all there is
            return [int(self.rng.geometric(here))]
        return self.rng.geometric(np.array([here, there] * (self.BLOCK // 2))).tolist()

    def run(self) -> Generator:
        env, k, on_toggle = self.env, self.k, self.on_toggle
        times: list[int] = []
        i = 0
        while True:
            if (self.eps_off if self.state else self.eps_on) <= 0.0:
                return  # absorbing state: the chain never leaves it
            if i == len(times):
                times, i = self._holding_times(), 0
            yield BoundaryTimeout(env, times[i])
            i += 1
            self.state = state = not self.state
            self.toggles += 1
            on_toggle(k, state)
