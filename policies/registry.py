"""Short names for policies (like Stable-Baselines3's ``policy_aliases``).

The CLI finds policies only through :func:`make_policy`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from desim_uav.errors import DesimError

_REGISTRY: dict[str, Callable[..., Any]] = {}


def register(name: str):
    """Class decorator: make a policy available as ``name``."""

    def deco(cls):
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return deco


def policy_names() -> list[str]:
    _load_builtins()
    return sorted(_REGISTRY)


def make_policy(name: str, **kwargs: Any):
    """A fresh policy instance by registry name, or a trained DQN from its run folder."""
    _load_builtins()
    if name not in _REGISTRY:
        from pathlib import Path

        if Path(name).is_dir():
            from policies.dqn.agent import DqnPolicy

            return DqnPolicy.load(name)
        raise DesimError(
            f"unknown policy {name!r}; choose one of {', '.join(sorted(_REGISTRY))} or give a trained run folder"
        )
    return _REGISTRY[name](**kwargs)


def _load_builtins() -> None:
    # importing the modules runs their @register decorators
    from policies import greedy, random_walk, tdma  # noqa: F401
