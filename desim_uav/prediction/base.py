"""The predictor interface, what fills :attr:`~desim_uav.observation.Observation.prob`.

A predictor answers P(w_d(t) = 1 | what the BS has seen before slot t) with
:meth:`prob`, and after each slot is told what the BS saw with :meth:`update`.

==============  ===============================================================
``stationary``  the long-run marginal 1 - prod_k (1 - pi_k p_dk); ignores history
``fa``          the paper's forward algorithm: argmax state, eq. (activation_t_1)
``bayes``       the exact Bayesian predictive filter over the 2^K joint states
``lstm``        a trained LSTM (see :mod:`desim_uav.prediction.lstm`)
``genie``       the true W(t) (a privileged predictor)
==============  ===============================================================
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from desim_uav.errors import DesimError


class Predictor(Protocol):
    name: str
    #: whether :meth:`prob` needs the slot's true activity (the genie)
    needs_truth: bool

    def reset(self, world) -> None: ...

    def prob(self, truth: np.ndarray | None = None) -> np.ndarray:
        """(D,) P(w_d(t) = 1 | past) for the coming slot."""
        ...

    def update(self, w: np.ndarray, seen: np.ndarray | None) -> None:
        """After the slot: the activity ``w``; ``seen`` marks the devices the BS observed (None: all)."""
        ...


class StationaryPredictor:
    """P(w_d = 1) = 1 - prod_k (1 - pi_k p_dk), the same every slot."""

    name = "stationary"
    needs_truth = False

    def reset(self, world) -> None:
        self._p = np.array(world.stationary_activity, dtype=float)
        self._p.setflags(write=False)

    def prob(self, truth=None) -> np.ndarray:
        return self._p

    def update(self, w, seen) -> None:
        return None


_CHAINS: dict[tuple, Any] = {}


def _world_chain(world):
    """The world's own traffic model as a JointChain, one per distinct (eps_on, eps_off, p_dk): the chain
    keeps the tables and likelihoods its filters share, so the many short simulations of one traffic model
    (held-out evaluations, test episodes) build them once."""
    params = [np.ascontiguousarray(a, dtype=float) for a in (world.eps_on, world.eps_off, world.activation)]
    key = tuple((a.shape, a.tobytes()) for a in params)
    chain = _CHAINS.get(key)
    if chain is None:
        from desim_uav.prediction.joint import JointChain

        if len(_CHAINS) >= 16:
            _CHAINS.clear()
        chain = _CHAINS[key] = JointChain.from_params(*params)
    return chain


class ForwardPredictor:
    """``fa`` or ``bayes`` over the world's own parameters (or ``chain``, e.g. fitted ones)."""

    needs_truth = False

    def __init__(self, method: str, chain=None):
        self.name = method
        self.method = method
        self.chain = chain

    def reset(self, world) -> None:
        from desim_uav.prediction.forward import OnlineFilter

        chain = self.chain or _world_chain(world)
        if chain.n_devices != world.n_devices:
            raise DesimError(f"predictor model has {chain.n_devices} devices but the scenario has {world.n_devices}")
        self._filter = OnlineFilter(chain, self.method)

    def prob(self, truth=None) -> np.ndarray:
        return self._filter.prob()

    def update(self, w, seen) -> None:
        self._filter.update(w, seen)


class GeniePredictor:
    """The true activity W(t) as a 0/1 'probability' (for genie-aided variants)."""

    name = "genie"
    needs_truth = True

    def reset(self, world) -> None:
        self._d = world.n_devices

    def prob(self, truth=None) -> np.ndarray:
        if truth is None:
            raise DesimError("the genie predictor needs the true activity; the simulator passes it")
        return np.asarray(truth, dtype=float)

    def update(self, w, seen) -> None:
        return None


def _lstm():
    from desim_uav.prediction.lstm import LstmPredictor

    return LstmPredictor()


PREDICTORS = {
    "stationary": StationaryPredictor,
    "fa": lambda: ForwardPredictor("fa"),
    "bayes": lambda: ForwardPredictor("bayes"),
    "genie": GeniePredictor,
    "lstm": _lstm,
}


def predictor_names() -> list[str]:
    return sorted(PREDICTORS)


def make_predictor(name: str):
    if name not in PREDICTORS:
        raise DesimError(f"unknown predictor {name!r}; choose one of {', '.join(predictor_names())}")
    return PREDICTORS[name]()
