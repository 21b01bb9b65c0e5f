"""The policy interface: what every scheduling-and-trajectory policy answers (Stable-Baselines3's
``predict`` convention). The simulation core calls it; the ``policies`` package implements it.

Every policy answers::

    action, state = policy.predict(observation, state=None, episode_start=None,
                                   deterministic=False)

where ``observation`` is a :class:`desim_uav.observation.Observation` and
``action`` an int array of shape (U, 2): the device each UAV schedules
(``-1`` for none) and its move (0 hover, 1 north, 2 south, 3 east, 4 west).
``reset(seed, context)`` is called before the first slot with the static
:class:`desim_uav.observation.PolicyContext`.

Subclasses override the private hooks :meth:`Policy._reset` and
:meth:`Policy._predict`, never the public methods. A policy that sets
``privileged = True`` receives the true activity in ``observation.active``;
every other policy gets ``None`` there. An object of another class with the same
``name``, ``privileged``, ``reset`` and ``predict`` runs too (a Stable-Baselines3 adapter,
the environments' stepped placeholder).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from desim_uav.observation import Observation, PolicyContext
from desim_uav.streams import stream


class Policy:
    """Base class of every scheduling-and-trajectory policy."""

    #: registry name (policies/registry.py)
    name: str = "policy"
    #: the traffic predictor that feeds ``prob`` unless the caller names one; None: the scenario's
    predictor: str | None = None
    #: whether the policy may see the true activity W(t) (the genie)
    privileged: bool = False

    def __init__(self) -> None:
        self.context: PolicyContext | None = None
        self.rng: np.random.Generator = stream(0, "policy")

    def reset(self, seed: int | None = None, context: PolicyContext | None = None) -> None:
        """Start a new run: reseed the policy's own stream and take the static context."""
        if context is not None:
            self.context = context
        if self.context is None:
            raise ValueError(f"{self.name}: the first reset() needs a PolicyContext")
        self.rng = stream(0 if seed is None else int(seed), "policy")
        self._reset(self.context)

    def predict(
        self,
        observation: Observation,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """The (U, 2) action for this slot, and ``state`` unchanged (policies here are memoryless)."""
        if not self.privileged and observation.active is not None:
            observation = observation.without_truth()
        return self._predict(observation, deterministic), state

    # -- hooks -----------------------------------------------------------------------
    def _reset(self, context: PolicyContext) -> None:
        """Prepare for a run (override)."""

    def _predict(self, obs: Observation, deterministic: bool) -> np.ndarray:
        raise NotImplementedError
