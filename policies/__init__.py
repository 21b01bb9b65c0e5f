"""Scheduling and trajectory policies behind one interface (:mod:`policies.base`).

Built in: ``random`` (the paper's RW), ``tdma``, ``greedy`` (greedy-AoI) and
``genie`` (greedy-AoI with the true activity). Get one with
:func:`make_policy`; list them with :func:`policy_names`.
"""

from __future__ import annotations

from policies.base import Policy, empty_action, move_toward
from policies.registry import make_policy, policy_names, register

__all__ = ["Policy", "empty_action", "make_policy", "move_toward", "policy_names", "register"]
