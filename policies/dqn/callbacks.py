"""Training options as callbacks: hooks the loop of :func:`policies.dqn.train.train` calls.

Every option of the trainer that is not part of Algorithm 1 itself is one
:class:`Callback` subclass, built only when its setting is on, so the loop
reads as Algorithm 1 with a few hook calls (Stable-Baselines3's callbacks,
CleanRL's single-file loop):

==========================  =============================  ==================================
option (``DqnConfig``)      callback                       hooks
==========================  =============================  ==================================
``demo``                    ``demo.Demonstrations``        :meth:`Callback.propose`
``update.shaping``          ``shaping.Shaping``            :meth:`Callback.learner_reward`
``eval``                    ``selection.BestSelector``     ``on_episode_end``, ``on_finish``, state
``train --tensorboard``     :class:`TensorBoard`           ``on_log``, ``on_finish``
==========================  =============================  ==================================

A callback with ``key`` set keeps state in the checkpoint under that key, so a
resumed run puts it back (:meth:`Callback.state_dict`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


class Callback:
    """One training option; every hook does nothing unless a subclass overrides it."""

    #: the checkpoint entry of this callback's state (None: it has none)
    key: str | None = None

    def propose(self, step: int, info: dict, uniform: Callable[[np.ndarray], int]) -> tuple[int, int] | None:
        """An action to take instead of the epsilon-greedy one, with its expert label (-1: none), or None.

        ``uniform(mask)`` draws a valid action from the trainer's generator."""
        return None

    def learner_reward(self, reward: float, parts: np.ndarray | None, obs: np.ndarray, next_obs: np.ndarray,
                       discount: float) -> tuple[float, np.ndarray | None]:
        """The reward (and its parts, reward decomposition) the replay memory stores for this step.
        Logged rewards and every evaluation keep r(t) of eq. (reward_function)."""
        return reward, parts

    def on_log(self, row: list, step: int) -> None:
        """After each log.csv row (one per episode)."""

    def on_episode_end(self, step: int, q, meta: Callable[[bool], dict], total: int) -> None:
        """At each episode end, after the log row and before a checkpoint; ``meta(finished)`` is the run's
        checkpoint metadata."""

    def on_finish(self, step: int, q, meta: Callable[[bool], dict]) -> None:
        """Once, when the last step is done, before the final checkpoint."""

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        return None


class TensorBoard(Callback):
    """The log.csv scalars as TensorBoard events (``train --tensorboard DIR``; needs the tensorboard package).

    Built before anything is written, so a missing package fails first; :meth:`open` starts the
    writer once the run knows its first step (a resumed run drops the events after its checkpoint,
    as log.csv does)."""

    def __init__(self, folder: str | Path, fields: tuple[str, ...]) -> None:
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:
            from desim_uav.errors import DesimError

            raise DesimError("--tensorboard needs the tensorboard package: pip install tensorboard "
                             "(or leave the option out)") from None
        self._writer_class, self.folder, self.fields = SummaryWriter, str(folder), fields
        self.writer = None

    def open(self, step: int) -> None:
        self.writer = self._writer_class(self.folder, purge_step=step if step else None)

    def on_log(self, row: list, step: int) -> None:
        for name, value in zip(self.fields, row, strict=True):
            self.writer.add_scalar(f"train/{name}", value, step)

    def on_finish(self, step: int, q, meta) -> None:
        self.writer.close()
