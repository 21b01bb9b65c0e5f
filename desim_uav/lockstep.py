"""Replications of one policy in lockstep: every replication's slot t decided by one call.

A policy that decides for a batch of observations at once (``predict_batch``, as
:class:`policies.state_policy.StatePolicy` and so the trained DQN do: one batched forward pass
per UAV turn) runs its replications side by side, one stepped :class:`~desim_uav.simulation.Simulation`
each. Each replication keeps its own world, random streams and predictor, so its record is the one
:func:`~desim_uav.simulation.simulate` gives for its seed alone (tested); only the policy's decisions
are batched. Any other policy runs its replications one after another.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from desim_uav.policy import Policy
from desim_uav.recorder import RunRecord
from desim_uav.scenario import Scenario
from desim_uav.simulation import Simulation, simulate
from desim_uav.world import build_world

#: replications stepped together at most: a larger batch's matrix products make OpenBLAS start its threads,
#: which on shared cores costs more than it gains (measured: docs/PERFORMANCE.md, "Evaluation cost")
MAX_BATCH = 10


def batches(policy: Any) -> bool:
    """Whether ``policy`` decides for a batch of observations (``predict_batch``)."""
    return callable(getattr(policy, "predict_batch", None))


def simulate_many(
    scenario: Scenario,
    policy: Policy,
    slots: int | None,
    seeds: Sequence[int],
    *,
    predictor: str | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[RunRecord]:
    """One record per seed, as ``[simulate(build_world(scenario, s), policy, slots, predictor=predictor) for s in
    seeds]``.

    ``predictor`` is a predictor name (None: the scenario's), built afresh for every replication.
    ``progress`` gets the slots finished, summed over the replications, about every 1024 slots of each.
    """
    if not batches(policy) or len(seeds) < 2:
        done = 0
        records = []
        for s in seeds:
            cb = None if progress is None else (lambda k, base=done: progress(base + k))
            records.append(simulate(build_world(scenario, s), policy, slots, predictor=predictor, progress=cb))
            done += records[-1].slots
            if progress is not None:
                progress(done)
        return records
    if len(seeds) > MAX_BATCH:
        records: list[RunRecord] = []
        for i in range(0, len(seeds), MAX_BATCH):
            base = sum(r.slots for r in records)
            cb = None if progress is None else (lambda k, base=base: progress(base + k))
            records += simulate_many(scenario, policy, slots, seeds[i:i + MAX_BATCH], predictor=predictor, progress=cb)
        return records
    sims = []
    for s in seeds:
        world = build_world(scenario, s)
        n = world.scenario.sim.slots if slots is None else int(slots)
        sims.append(Simulation(world, policy, n, predictor=predictor))
    observations = [sim.start() for sim in sims]
    live = [i for i, sim in enumerate(sims) if not sim.done]
    t = 0
    while live:
        actions = policy.predict_batch([observations[i] for i in live])
        for i, action in zip(live, actions, strict=True):
            sims[i].act(action)
            observations[i] = sims[i].observation
        live = [i for i in live if not sims[i].done]
        t += 1
        if progress is not None and ((t & 1023) == 0 or not live):
            progress(sum(min(t, sim.slots) for sim in sims))
    return [sim.record for sim in sims]
