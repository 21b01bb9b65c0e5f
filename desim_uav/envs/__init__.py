"""Reinforcement-learning adapters over the same SimPy model (the ``rl`` extra).

Importing this package registers ``desim_uav/UavAoI-v0`` with Gymnasium::

    import gymnasium, desim_uav.envs
    env = gymnasium.make("desim_uav/UavAoI-v0", scenario="paper", predictor="fa")

and provides :class:`UavAoIParallelEnv`, a PettingZoo ``ParallelEnv`` with one
agent per UAV. Neither copies the dynamics: both drive a stepped
:class:`~desim_uav.simulation.Simulation` from one decision point to the next.
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - depends on the installed extras
    raise ImportError("desim_uav.envs needs the rl extra: pip install 'desim-uav[rl]'") from exc

from desim_uav.envs.gym_env import UavAoIEnv

ENV_ID = "desim_uav/UavAoI-v0"
if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="desim_uav.envs.gym_env:UavAoIEnv")


def __getattr__(name: str):
    if name == "UavAoIParallelEnv":  # PettingZoo is imported only when asked for
        from desim_uav.envs.pz_env import UavAoIParallelEnv

        return UavAoIParallelEnv
    raise AttributeError(name)


__all__ = ["ENV_ID", "UavAoIEnv", "UavAoIParallelEnv"]
