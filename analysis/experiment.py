"""Running policies on scenarios: one run, replications, and comparisons under common random numbers.

Replication r of a run with master seed X uses seed X + r, so any single
replication can be rerun alone with ``--seed X+r``. Every policy of a
comparison sees the same seeds, hence the same event and activity traces.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from analysis.confidence import aggregate
from analysis.metrics import series, summarize
from desim_uav.scenario import load_scenario
from desim_uav.simulation import simulate
from policies import make_policy


def parse_policy_spec(spec: str) -> tuple[str, str | None]:
    """``"greedy@fa"`` -> ``("greedy", "fa")``; ``"tdma"`` -> ``("tdma", None)``.

    The part after ``@`` names the traffic predictor that feeds the policy's
    ``prob``, overriding the scenario's ``observation.predictor``.
    """
    name, _, pred = spec.partition("@")
    return name, (pred or None)


def run_once(
    scenario: Any,
    policy: str,
    slots: int | None = None,
    seed: int | None = None,
    *,
    full: bool = False,
    progress: Callable[[int], None] | None = None,
    warmup: int | None = None,
    predictor: str | None = None,
):
    """One replication; returns ``(record, summary)``.

    ``predictor`` (a name, see :func:`desim_uav.prediction.make_predictor`)
    overrides the scenario's ``observation.predictor``.
    """
    sc = load_scenario(scenario)
    name, spec_pred = parse_policy_spec(policy)
    pol = make_policy(name)
    # a trained DQN brings the predictor it was trained with
    pred = spec_pred or predictor or getattr(pol, "predictor", None)
    rec = simulate(sc, pol, slots, seed=seed, full=full, progress=progress, predictor=pred)
    return rec, summarize(rec, warmup)


def run_replications(
    scenario: Any,
    policy: str,
    slots: int | None,
    seed: int,
    replications: int,
    *,
    progress: Callable[[int], None] | None = None,
    keep_series: bool = False,
    warmup: int | None = None,
    predictor: str | None = None,
) -> dict[str, Any]:
    """``replications`` runs with seeds ``seed .. seed+R-1``; means, t-intervals and per-run values.

    ``progress`` receives the number of slots finished so far, over all replications.
    """
    sc = load_scenario(scenario)
    n = sc.sim.slots if slots is None else slots
    summaries = []
    first_series = None
    used_predictor = None
    for r in range(replications):
        base = r * n
        cb = (lambda k, base=base: progress(base + k)) if progress else None
        rec, summ = run_once(sc, policy, n, seed + r, progress=cb, warmup=warmup, predictor=predictor)
        used_predictor = rec.meta["predictor"]
        summ = {"seed": seed + r, **summ}
        summaries.append(summ)
        if keep_series and r == 0:
            first_series = series(rec, warmup)
        if progress:
            progress(base + n)
    out: dict[str, Any] = {
        "scenario": sc.name,
        "policy": policy,
        "predictor": used_predictor,
        "slots": n,
        "seed": seed,
    }
    if replications == 1:
        out.update({k: v for k, v in summaries[0].items() if k != "seed"})
    else:
        agg = aggregate([{k: v for k, v in s.items() if k != "seed"} for s in summaries])
        agg["replications"] = summaries
        out.update(agg)
    out["n_replications"] = replications
    if keep_series:
        out["_series"] = first_series
    return out
