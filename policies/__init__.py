"""Scheduling and trajectory policies behind one interface (:mod:`policies.base`).

Built in: ``random`` (the paper's RW), ``tdma``, ``greedy`` (greedy-AoI, fed
the forward algorithm), ``greedy-blind`` (the same rule fed the stationary
law) and ``genie`` (greedy-AoI with the true activity). Get one with
:func:`make_policy` or from a spec such as ``greedy@bayes`` with
:func:`resolve_policy`; list them with :func:`policy_names`. A trained DQN
run folder (:mod:`policies.dqn`) and ``sb3:MODEL.zip`` (:mod:`policies.sb3`)
are policies too.

``policies`` imports only ``desim_uav``; ``analysis``, ``paper_figures`` and
the command line import it (import-linter contracts in ``setup.cfg``).
"""

from __future__ import annotations

from policies.base import Policy, empty_action, move_toward
from policies.registry import make_policy, policy_names, register, resolve_policy

__all__ = ["Policy", "empty_action", "make_policy", "move_toward", "policy_names", "register", "resolve_policy"]
