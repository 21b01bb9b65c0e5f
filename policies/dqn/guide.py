"""Guided exploration (``DqnConfig.guide``; not in the paper, default 'none': off).

Algorithm 1, line 12 explores with a uniformly random valid action. With
``guide = "greedy"`` a share ``guide_fraction`` of those exploring steps take
instead the action that the greedy-AoI policy (``policies/greedy.py``) would
give the deciding UAV, fed by the trainer's own predictor: greedy-genie for
genie-DRL, greedy@fa for FA-DRL. An away UAV's move is ignored by the model, so
its guided action hovers. If the action is masked (an earlier UAV of the slot
took the device), the step explores uniformly after all.

It changes only which transitions reach the replay memory: DQN is off-policy,
its targets and its greedy action are those of Algorithm 1, and the share of
guided steps falls with epsilon. The point is the data: uniform exploration
rarely strings together the moves that bring a UAV to an old active device and
so rarely shows the learner what a good schedule earns.
"""

from __future__ import annotations

import numpy as np

from desim_uav.envs.features import encode_action
from desim_uav.simulation import policy_context
from policies.registry import make_policy


class Guide:
    """The guide policy's action for one UAV of the current slot of an :class:`~desim_uav.envs.core.EnvCore`."""

    def __init__(self, name: str, core) -> None:
        self.policy = make_policy(name)
        self.core = core
        self._sim = None
        self._t = -1
        self._rows: list[list[int]] = []

    def action(self, turn: int, mask: np.ndarray) -> int | None:
        """The guide's action for UAV ``turn`` as a discrete action, or None where ``mask`` forbids it."""
        core = self.core
        sim, t = core.sim, int(core.obs.t)
        if sim is not self._sim:  # a new episode: the guide starts afresh on its world
            self.policy.reset(0, policy_context(sim.world))
            self._sim, self._t = sim, -1
        if t != self._t:  # one slot action per slot, computed before any UAV of it decides
            self._rows = self.policy.predict(core.obs)[0].tolist()
            self._t = t
        dev, mv = self._rows[turn]
        if core.obs.tolist("away")[turn]:  # an away UAV's move is ignored; the mask asks for 'hover'
            mv = 0
        a = encode_action(dev, mv)
        return a if mask[a] else None
