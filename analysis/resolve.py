"""From what a user writes to what the core runs, in one place: scenario names and files, policy specs.

The simulation core (:mod:`desim_uav.simulation`) takes built objects: a
:class:`~desim_uav.world.World`, a policy object and a predictor. Everything a
person types is turned into those here, once per run, and the command line, the
experiments (:mod:`analysis.experiment`), the sweep worker and the figures call
this module:

- a scenario: a preset name, a ``.toml`` path, a dict or a :class:`~desim_uav.scenario.Scenario`
  (:func:`scenario`);
- a policy spec: a name, ``name@predictor``, ``module:Class``, a trained run folder or
  ``sb3:MODEL.zip`` (:func:`policy`; the precedence of predictors is
  :func:`policies.registry.resolve_policy`'s);
- both, built and run: :func:`simulate`.

>>> from analysis import simulate
>>> rec = simulate("paper", "greedy@fa", slots=500, seed=1)   # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from desim_uav.recorder import RunRecord
from desim_uav.scenario import Scenario, load_scenario
from desim_uav.simulation import simulate as run_world
from desim_uav.world import World, build_world
from policies.registry import resolve_policy


def scenario(source: Any) -> Scenario:
    """The :class:`Scenario` of a preset name, a ``.toml`` path, a dict, a World or a Scenario."""
    if isinstance(source, World):
        return source.scenario
    return load_scenario(source)


def world(source: Any, seed: int | None = None) -> World:
    """The built world of ``source`` (anything :func:`scenario` takes) for ``seed`` (default the scenario's);
    a World whose seed is ``seed`` (or no seed asked) is returned as it is."""
    if isinstance(source, World) and (seed is None or int(seed) == source.seed):
        return source
    return build_world(scenario(source), seed)


def policy(spec: Any, predictor: str | None = None) -> tuple[Any, str | None]:
    """(policy object, predictor name or None: the scenario's) of a spec or a policy object."""
    return resolve_policy(spec, predictor)


def simulate(
    scenario: Any,
    policy: Any,
    slots: int | None = None,
    *,
    seed: int | None = None,
    predictor: Any = None,
    full: bool = False,
    progress: Callable[[int], None] | None = None,
) -> RunRecord:
    """Resolve ``scenario`` and ``policy`` (as on the command line) once, build the world for ``seed`` and run it.

    ``predictor``: a predictor object or name; None takes the spec's ``@predictor``, else the
    policy's own default, else the scenario's ``observation.predictor``.
    """
    if predictor is None or isinstance(predictor, str):
        pol, predictor = resolve_policy(policy, predictor)
    else:  # a predictor object is kept as it is
        pol = resolve_policy(policy, None)[0]
    return run_world(world(scenario, seed), pol, slots, predictor=predictor, full=full, progress=progress)
