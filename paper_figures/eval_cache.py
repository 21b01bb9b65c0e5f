"""Evaluations of a policy over replications, cached under ``OUT/evals``: a rerun reads them back."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from desim_uav.recorder import atomic_savez
from desim_uav.scenario import load_scenario
from paper_figures.agent_cache import digest
from paper_figures.runner import Progress, report
from paper_figures.writers import write_json


def evaluate(out_dir: Path, scenario, policy: str, slots: int, seed: int, replications: int,
             progress: Progress | None = None, label: str = "", key: str | None = None) -> dict[str, Any]:
    """:func:`analysis.experiment.run_replications` with every replication's series, cached under ``OUT/evals``: a rerun reads it back.

    ``key`` names what the policy is (a registry spec, or an agent folder's
    name); with the scenario's digest, slots, seed and replications it keys the cache.
    """
    from analysis.experiment import run_replications

    sc = load_scenario(scenario)
    name = key or Path(policy).name
    stem = f"{name}_{digest(sc)}_n{slots}_s{seed}_r{replications}".replace("@", "-at-")
    base = Path(out_dir) / "evals" / stem
    js, npz = base.with_suffix(".json"), base.with_suffix(".npz")
    if js.exists() and npz.exists():
        res = json.loads(js.read_text())
        with np.load(npz) as data:
            res["_curves"] = {k: data[k] for k in data.files}
        return res
    what = f"{label}evaluate {name}"
    total = slots * replications
    res = run_replications(sc, policy, slots, seed, replications, keep_series="all",
                           progress=(lambda k: report(progress, what, k, total)) if progress else None)
    atomic_savez(npz, res["_curves"])
    write_json(js, {k: v for k, v in res.items() if k != "_curves"})
    return res
