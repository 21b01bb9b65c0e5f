"""The paper's DQN (Sec. V-C): trainer, checkpoints, and a trained run folder as a policy."""

from __future__ import annotations

from policies.dqn.config import DqnConfig

__all__ = ["DqnConfig"]
