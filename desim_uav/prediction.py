"""Traffic predictors: what fills :attr:`Observation.prob`.

A predictor answers P(w_d(t) = 1 | what the BS has seen before slot t) and is
told, after each slot, what the BS saw. Only the ``stationary`` predictor is
here so far: the long-run marginal 1 - prod_k (1 - pi_k p_dk), which ignores
the history. The forward algorithm, the exact Bayesian filter and the LSTM
plug into the same two methods.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from desim_uav.errors import DesimError


class Predictor(Protocol):
    def reset(self, world) -> None: ...

    def prob(self) -> np.ndarray:
        """(D,) P(w_d(t) = 1 | past) for the coming slot."""
        ...

    def update(self, w: np.ndarray, seen: np.ndarray | None) -> None:
        """After the slot: the activity ``w`` and, if the BS sees only served devices, ``seen``."""
        ...


class StationaryPredictor:
    """P(w_d = 1) = 1 - prod_k (1 - pi_k p_dk), the same every slot."""

    name = "stationary"

    def reset(self, world) -> None:
        self._p = np.array(world.stationary_activity, dtype=float)
        self._p.setflags(write=False)

    def prob(self) -> np.ndarray:
        return self._p

    def update(self, w: np.ndarray, seen: np.ndarray | None) -> None:
        return None


PREDICTORS = {"stationary": StationaryPredictor}


def make_predictor(name: str) -> Predictor:
    if name not in PREDICTORS:
        raise DesimError(f"unknown predictor {name!r}; choose one of {', '.join(sorted(PREDICTORS))}")
    return PREDICTORS[name]()
