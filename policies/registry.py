"""Policies by name (like Stable-Baselines3's ``policy_aliases``), and policy specs such as ``greedy@fa``.

The built-in policies are an explicit table of ``module:Class`` names,
imported on first use (so this module imports none of them, and the DQN's
torch only when a run folder is asked for); a user's own class joins with
:func:`register` (in the same process), through the entry point group
``desim_uav.policies`` of an installed package (``name = "module:Class"``), or
by its import path ``module:Class`` (importable, or a module file in the
current folder), which works on the command line and in sweeps. A spec is a name, optionally
``@predictor``, a trained DQN run folder, or ``sb3:MODEL.zip`` (a
Stable-Baselines3 model trained on the Gymnasium environment). The simulation core takes policy
objects only; :mod:`analysis.resolve` turns specs into them (``analysis.simulate(sc, "greedy@fa")``).

Which predictor feeds a policy: the spec's ``@predictor``, else the caller's
``predictor`` (``--predictor``), else the policy's own default (its
``predictor`` attribute: the FA for ``greedy``, the training predictor for a
DQN run), else the scenario's ``observation.predictor``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from importlib import import_module
from importlib.metadata import entry_points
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
#: the entry point group through which an installed package offers policies (``name = "module:Class"``)
PLUGIN_GROUP = "desim_uav.policies"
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
    """The built-in, registered and installed (entry point) policies' names."""
    return sorted({*BUILTINS, *_USER, *_plugins()})


def _plugins() -> dict[str, Any]:
    return {ep.name: ep for ep in entry_points(group=PLUGIN_GROUP) if ep.name not in BUILTINS}


def policy_class(name: str) -> type:
    if name in _USER:
        return _USER[name]
    if name in BUILTINS:
        return _load(BUILTINS[name])
    plugin = _plugins().get(name)
    if plugin is not None:
        return _checked(plugin.load(), f"{name} (entry point {plugin.value} of group {PLUGIN_GROUP})")
    if ":" in name:
        return _import_class(name)
    raise DesimError(f"unknown policy {name!r}; choose one of {', '.join(policy_names())}, or give module:Class, "
                     "a trained run folder or sb3:MODEL.zip")


def _import_class(target: str) -> type:
    """``module:Class``: importable, or a module file in the current folder."""
    module, _, attr = target.partition(":")
    try:
        try:
            mod = import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module.split(".")[0] or os.getcwd() in sys.path:
                raise
            sys.path.append(os.getcwd())  # as `python -m` would find it
            mod = import_module(module)
    except ModuleNotFoundError as exc:
        raise DesimError(f"policy {target!r}: no module named {exc.name!r}; put it on PYTHONPATH or in the "
                         "current folder") from None
    except Exception as exc:  # the user's module failed while importing: its own error, on one line
        raise DesimError(f"policy {target!r}: importing {module} failed: {type(exc).__name__}: {exc}") from None
    if not hasattr(mod, attr):
        raise DesimError(f"policy {target!r}: module {module} has no {attr!r}")
    return _checked(getattr(mod, attr), target)


def _checked(cls: Any, what: str) -> type:
    if not (isinstance(cls, type) and callable(getattr(cls, "predict", None)) and callable(getattr(cls, "reset", None))):
        raise DesimError(f"policy {what}: not a policy class (subclass policies.Policy, which has reset and predict)")
    return cls


def _load(target: str) -> Any:
    module, _, attr = target.partition(":")
    return getattr(import_module(module), attr)


def make_policy(name: str, **kwargs: Any):
    """A fresh policy instance by registry name, a trained DQN from its run folder, or ``sb3:MODEL.zip``."""
    if name.startswith(SB3_PREFIX):
        return _load(SB3)(name[len(SB3_PREFIX):], **kwargs)
    if name not in BUILTINS and name not in _USER and Path(name).is_dir():
        return _load(RUN_FOLDER).load(name)
    policy = policy_class(name)(**kwargs)
    if getattr(policy, "name", None) in (None, "policy"):  # a class without its own name is known by its spec
        policy.name = name
    return policy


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
