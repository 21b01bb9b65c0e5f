"""Policies by name (like Stable-Baselines3's ``policy_aliases``), and policy specs such as ``greedy@fa``.

The built-in policies are an explicit table of ``module:Class`` names,
imported on first use (so this module imports none of them, and the DQN's
torch only when a run folder is asked for); a user's own class joins with
:func:`register`. A spec is a name, optionally
``@predictor``, a trained DQN run folder, or ``sb3:MODEL.zip`` (a
Stable-Baselines3 model trained on the Gymnasium environment). The simulation core takes specs
too (``desim_uav.simulation.simulate(sc, "greedy@fa")``): it finds
:func:`resolve_policy` through the ``desim_uav.policy_specs`` entry point of
``setup.cfg``, so the core never imports this package.

Which predictor feeds a policy: the spec's ``@predictor``, else the caller's
``predictor`` (``--predictor``), else the policy's own default (its
``predictor`` attribute: the FA for ``greedy``, the training predictor for a
DQN run), else the scenario's ``observation.predictor``.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from pathlib import Path
from typing import Any

from desim_uav.errors import DesimError

#: name -> "module:Class" of the built-in policies
BUILTINS = {
    "random": "policies.random_walk:RandomWalk",
    "tdma": "policies.tdma:Tdma",
    "greedy": "policies.greedy:GreedyAoI",
    "greedy-blind": "policies.greedy:BlindGreedyAoI",
    "genie": "policies.greedy:GenieGreedy",
}
#: the class whose ``load(folder)`` turns a trained run folder into a policy
RUN_FOLDER = "policies.dqn.agent:DqnPolicy"
#: ``sb3:MODEL.zip``: a Stable-Baselines3 model as a policy
SB3_PREFIX, SB3 = "sb3:", "policies.sb3:Sb3Policy"
_USER: dict[str, Callable[..., Any]] = {}


def register(name: str):
    """Class decorator: make your own policy class available as ``name`` (a built-in name may not be reused)."""

    def deco(cls):
        if name in BUILTINS:
            raise DesimError(f"register({name!r}): a built-in policy has that name; choose another")
        cls.name = name
        _USER[name] = cls
        return cls

    return deco


def policy_names() -> list[str]:
    return sorted({*BUILTINS, *_USER})


def policy_class(name: str) -> type:
    if name in _USER:
        return _USER[name]
    if name not in BUILTINS:
        raise DesimError(f"unknown policy {name!r}; choose one of {', '.join(policy_names())} or give a trained run folder or sb3:MODEL.zip")
    return _load(BUILTINS[name])


def _load(target: str) -> Any:
    module, _, attr = target.partition(":")
    return getattr(import_module(module), attr)


def make_policy(name: str, **kwargs: Any):
    """A fresh policy instance by registry name, a trained DQN from its run folder, or ``sb3:MODEL.zip``."""
    if name.startswith(SB3_PREFIX):
        return _load(SB3)(name[len(SB3_PREFIX):], **kwargs)
    if name not in BUILTINS and name not in _USER and Path(name).is_dir():
        return _load(RUN_FOLDER).load(name)
    return policy_class(name)(**kwargs)


def parse_policy_spec(spec: str) -> tuple[str, str | None]:
    """``"greedy@fa"`` -> ``("greedy", "fa")``; ``"tdma"`` -> ``("tdma", None)``.

    The part after ``@`` names the traffic predictor that feeds the policy's ``prob``.
    """
    name, _, pred = spec.partition("@")
    return name, (pred or None)


def resolve_policy(spec: Any, predictor: str | None = None) -> tuple[Any, str | None]:
    """(policy object, predictor name or None) for a spec such as ``"greedy@fa"`` or a run folder.

    The predictor follows the order of the module docstring; None leaves the
    scenario's. A policy object passes through; the simulator resets it at the
    start of every run, so one object serves every replication.
    """
    if not isinstance(spec, str):
        return spec, predictor or getattr(spec, "predictor", None)
    name, spec_pred = parse_policy_spec(spec)
    if spec_pred and predictor and spec_pred != predictor:
        raise DesimError(f"policy {spec!r} names the predictor {spec_pred!r} but --predictor is {predictor!r}; "
                         f"drop one of them")
    pol = make_policy(name)
    return pol, spec_pred or predictor or getattr(pol, "predictor", None)
