"""Running policies on scenarios: one run, replications, and comparisons under common random numbers.

Replication r of a run with master seed X uses seed X + r, so any single
replication can be rerun alone with ``--seed X+r``. Every policy of a
comparison sees the same seeds, hence the same event and activity traces.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from analysis import resolve
from analysis.confidence import aggregate
from desim_uav.lockstep import MAX_BATCH, batches, simulate_many
from desim_uav.metrics import series, summarize


def run_once(
    scenario: Any,
    policy: Any,
    slots: int | None = None,
    seed: int | None = None,
    *,
    full: bool = False,
    progress: Callable[[int], None] | None = None,
    warmup: int | None = None,
    predictor: str | None = None,
):
    """One replication; returns ``(record, summary)``.

    ``scenario`` and ``policy`` are anything :func:`analysis.resolve.simulate` takes;
    ``predictor`` (a name, see :func:`desim_uav.prediction.make_predictor`)
    overrides the scenario's ``observation.predictor``.
    """
    rec = resolve.simulate(scenario, policy, slots, seed=seed, full=full, progress=progress, predictor=predictor)
    return rec, summarize(rec, warmup)


def run_seeds(
    scenario: Any,
    policy: Any,
    slots: int | None,
    seeds: list[int],
    *,
    warmup: int | None = None,
    predictor: str | None = None,
) -> list[dict[str, Any]]:
    """One result per seed, each what ``run_replications(scenario, policy, slots, seed, 1, keep_series="first",
    warmup=warmup, predictor=predictor)`` gives for that seed; a policy that decides for a batch runs the seeds
    side by side (:func:`desim_uav.lockstep.simulate_many`, the same records). All records are held at once:
    pass at most :data:`~desim_uav.lockstep.MAX_BATCH` seeds of a batching policy at a time to bound memory."""
    sc = resolve.scenario(scenario)
    n = sc.sim.slots if slots is None else slots
    pol, pred = resolve.policy(policy, predictor)
    name = policy if isinstance(policy, str) else getattr(policy, "name", type(policy).__name__)
    out = []
    for seed, rec in zip(seeds, simulate_many(sc, pol, n, list(seeds), predictor=pred), strict=True):
        summary = summarize(rec, warmup)
        out.append({"scenario": sc.name, "policy": name, "predictor": rec.meta["predictor"], "slots": n, "seed": seed,
                    **summary, "n_replications": 1, "_series": series(rec, warmup)})
    return out


def run_replications(
    scenario: Any,
    policy: str,
    slots: int | None,
    seed: int,
    replications: int,
    *,
    progress: Callable[[int], None] | None = None,
    keep_series: str | None = None,
    warmup: int | None = None,
    predictor: str | None = None,
) -> dict[str, Any]:
    """``replications`` runs with seeds ``seed .. seed+R-1``; means, t-intervals and per-run values.

    ``progress`` receives the number of slots finished so far, over all replications.
    ``keep_series``: ``"first"`` adds ``_series``, the per-slot series of
    :func:`desim_uav.metrics.series` of the first replication; ``"all"`` adds
    ``_curves``, each series as an (R, T') array, one row per replication (for
    pointwise bands), and then ``ci95`` and ``replications`` are there even for R = 1.
    With one replication and no ``"all"`` the means are the run's own values.
    """
    if keep_series not in (None, "first", "all"):
        raise ValueError(f"keep_series: None, 'first' or 'all', got {keep_series!r}")
    sc = resolve.scenario(scenario)
    n = sc.sim.slots if slots is None else slots
    pol, pred = resolve.policy(policy, predictor)  # once: a run folder is read from disk once
    summaries = []
    kept: dict[str, list] = {}
    used_predictor = None
    # a policy that decides for a batch runs MAX_BATCH replications side by side (desim_uav.lockstep: the same
    # records); any other, one at a time
    chunk = MAX_BATCH if batches(pol) else 1
    for first in range(0, replications, chunk):
        seeds = [seed + r for r in range(first, min(first + chunk, replications))]
        cb = (lambda k, base=first * n: progress(base + k)) if progress else None
        for r, rec in enumerate(simulate_many(sc, pol, n, seeds, predictor=pred, progress=cb), start=first):
            used_predictor = rec.meta["predictor"]
            summaries.append({"seed": seed + r, **summarize(rec, warmup)})
            if keep_series == "all" or (keep_series == "first" and r == 0):
                for key, values in series(rec, warmup).items():
                    kept.setdefault(key, []).append(values)
        if progress:
            progress(first * n + len(seeds) * n)
    out: dict[str, Any] = {
        "scenario": sc.name,
        "policy": policy if isinstance(policy, str) else getattr(policy, "name", type(policy).__name__),
        "predictor": used_predictor,
        "slots": n,
        "seed": seed,
    }
    if replications == 1 and keep_series != "all":
        out.update({k: v for k, v in summaries[0].items() if k != "seed"})
    else:
        agg = aggregate([{k: v for k, v in s.items() if k != "seed"} for s in summaries])
        agg["replications"] = summaries
        out.update(agg)
    out["n_replications"] = replications
    if keep_series == "first":
        out["_series"] = {k: v[0] for k, v in kept.items()}
    elif keep_series == "all":
        out["_curves"] = {k: np.stack(v) for k, v in kept.items()}
    return out
