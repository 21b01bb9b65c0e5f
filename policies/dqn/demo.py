"""Learning from demonstrations (``DqnConfig.demo``; not in the paper, default None: off).

DQfD (Hester et al., "Deep Q-learning from Demonstrations", AAAI 2018), in the
form this trainer needs. With ``demo.policy = "greedy"``:

1. The first ``demo.steps`` environment steps are acted by the demonstrator,
   the greedy-AoI policy (``policies/greedy.py``) fed by the trainer's own
   predictor (greedy-genie for genie-DRL, greedy@fa for FA-DRL), through
   :class:`Demonstrator` (an away UAV's move is ignored by the model, so its
   demonstrated action hovers; an action the mask forbids is replaced by a
   uniformly random one, without an expert label). Those transitions
   carry the demonstrator's action as their *expert* action and stay in the
   replay memory for the whole run (``ReplayBuffer(keep=demo.steps)``).
2. Every gradient step adds to the TD loss ``demo.weight`` x DQfD's
   large-margin loss on the expert rows of the mini-batch::

       J_E = (1/B) sum_{b: expert} [ max_a ( Q(s_b, a) + l(a_E, a) ) - Q(s_b, a_E) ],
       l(a_E, a) = demo.margin if a != a_E else 0,

   which is 0 once the expert's action leads every other by the margin. The
   TD loss is the whole of Algorithm 1's, on all rows, demonstrations included.
3. After the demonstrations the agent acts as in Algorithm 1 (epsilon-greedy
   on its own Q). The epsilon schedule runs from step 0 all the same (log.csv
   shows it), so ``exploration.start`` sets how much the agent explores after them.

The TD part learns what the demonstrator's schedule earns (the demonstrations
are on-policy data for it), the margin keeps the greedy action of Q close to
the demonstrator's where TD has not yet found better, and the learner improves
on it where the values say so. The margin is in the units of Q, i.e. of the
rewards times ``reward_scale``. The max runs over all actions, valid or not: a
masked action is never chosen, so pushing its value down costs nothing.
"""

from __future__ import annotations

import numpy as np
import torch

from desim_uav.envs.features import encode_action
from desim_uav.simulation import policy_context
from policies.dqn.callbacks import Callback
from policies.registry import make_policy


class Demonstrator:
    """A registered policy's action for one UAV of the current slot of an environment, read through its
    :class:`~desim_uav.envs.core.EnvView`."""

    def __init__(self, name: str, view) -> None:
        self.policy = make_policy(name)
        self.view = view
        self._world = None
        self._t = -1
        self._rows: list[list[int]] = []

    def action(self, turn: int, mask: np.ndarray) -> int | None:
        """The policy's action for UAV ``turn`` as a discrete action, or None where ``mask`` forbids it."""
        world, obs = self.view.world, self.view.observation
        t = int(obs.t)
        if world is not self._world:  # a new episode: the policy starts afresh on its world
            self.policy.reset(0, policy_context(world))
            self._world, self._t = world, -1
        if t != self._t:  # one slot action per slot, computed before any UAV of it decides
            self._rows = self.policy.predict(obs)[0].tolist()
            self._t = t
        dev, mv = self._rows[turn]
        if obs.tolist("away")[turn]:  # an away UAV's move is ignored; the mask asks for 'hover'
            mv = 0
        a = encode_action(dev, mv)
        return a if mask[a] else None


class Demonstrations(Callback):
    """The first ``steps`` steps are acted by the demonstrator, its action the expert label (step 1 above)."""

    def __init__(self, name: str, view, steps: int) -> None:
        self.demonstrator = Demonstrator(name, view)
        self.steps = int(steps)

    def propose(self, step: int, info: dict, uniform):
        if step >= self.steps:
            return None
        mask = info["action_mask"]
        action = self.demonstrator.action(info["uav"], mask)
        return (uniform(mask), -1) if action is None else (action, action)


def margin_terms(q_s: torch.Tensor, expert: torch.Tensor, margin: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Per row: J_E's summand (0 for rows without an expert), the argmax of Q + l, and the expert mask."""
    has = expert >= 0
    a_e = expert.clamp(min=0)
    bonus = torch.full_like(q_s, float(margin))
    bonus.scatter_(1, a_e[:, None], 0.0)
    best, pick = (q_s + bonus).max(dim=1)
    term = (best - q_s.gather(1, a_e[:, None]).squeeze(1)) * has
    return term, pick, has


def margin_loss(q_s: torch.Tensor, expert: torch.Tensor, margin: float) -> torch.Tensor:
    """J_E of the module docstring (differentiable; the mean over the whole batch)."""
    term, _, _ = margin_terms(q_s, expert, margin)
    return term.sum() / q_s.shape[0]

