"""Evaluations of a policy over replications, cached under ``OUT/evals``: a rerun reads them back.

:func:`evaluate` computes one in this process when it is not cached.
:func:`run_ahead` computes many at once before the scripts run, one
replication per task through the sweeps' scheduler (with the agents'
trainings, so an agent's evaluations start as soon as it is trained); each
lands in the cache exactly as :func:`evaluate` would write it.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from desim_uav.recorder import atomic_savez
from desim_uav.scenario import dump_toml, load_scenario
from paper_figures.agent_cache import digest
from paper_figures.runner import Progress, report
from paper_figures.writers import write_json

#: the progress label of the evaluations run ahead (replications over all policies)
EVAL_LABEL = "evaluate (runs)"
#: what a one-replication result of run_replications holds beside the run's metrics
_HEADER = ("scenario", "policy", "predictor", "slots", "seed", "n_replications")


@dataclass(frozen=True)
class Request:
    """One evaluation: ``policy`` (a registry spec or an agent folder) on ``scenario_toml``, replications
    ``seed .. seed + replications - 1``; ``key`` names the policy in the cache."""

    scenario_toml: str
    policy: str
    slots: int
    seed: int
    replications: int
    key: str
    agent_id: str | None = None

    @cached_property
    def stem(self) -> str:
        return (f"{self.key}_{digest(load_scenario(tomllib.loads(self.scenario_toml)))}"
                f"_n{self.slots}_s{self.seed}_r{self.replications}").replace("@", "-at-")


def request(scenario, policy: str, slots: int, seed: int, replications: int, key: str | None = None,
            agent_id: str | None = None) -> Request:
    return Request(dump_toml(load_scenario(scenario), with_docs=False), policy, slots, seed, replications,
                   key or Path(policy).name, agent_id)


def _paths(out_dir: Path, req: Request) -> tuple[Path, Path]:
    base = Path(out_dir) / "evals" / req.stem
    return base.with_suffix(".json"), base.with_suffix(".npz")


def _read(out_dir: Path, req: Request) -> dict[str, Any] | None:
    js, npz = _paths(out_dir, req)
    if not (js.exists() and npz.exists()):
        return None
    res = json.loads(js.read_text())
    with np.load(npz) as data:
        res["_curves"] = {k: data[k] for k in data.files}
    return res


def _write(out_dir: Path, req: Request, res: dict[str, Any]) -> None:
    js, npz = _paths(out_dir, req)
    atomic_savez(npz, res["_curves"])
    write_json(js, {k: v for k, v in res.items() if k != "_curves"})


def evaluate(out_dir: Path, scenario, policy: str, slots: int, seed: int, replications: int,
             progress: Progress | None = None, label: str = "", key: str | None = None) -> dict[str, Any]:
    """:func:`analysis.experiment.run_replications` with every replication's series, cached under ``OUT/evals``: a rerun reads it back.

    ``key`` names what the policy is (a registry spec, or an agent folder's
    name); with the scenario's digest, slots, seed and replications it keys the cache.
    """
    from analysis.experiment import run_replications

    sc = load_scenario(scenario)
    req = request(sc, policy, slots, seed, replications, key)
    res = _read(out_dir, req)
    if res is not None:
        return res
    what = f"{label}evaluate {req.key}"
    total = slots * replications
    res = run_replications(sc, policy, slots, seed, replications, keep_series="all",
                           progress=(lambda k: report(progress, what, k, total)) if progress else None)
    _write(out_dir, req, res)
    return res


@dataclass(frozen=True)
class _Replication:
    """Replication ``r`` of ``req`` as a scheduler run."""

    req: Request
    r: int

    @property
    def agent_id(self) -> str | None:
        return self.req.agent_id

    def task(self, agent_files: dict[str, bytes] | None) -> dict[str, Any]:
        q = self.req
        return {"kind": "run", "agent_files": agent_files, "run_id": f"{q.stem}#{self.r}",
                "scenario_toml": q.scenario_toml, "policy": q.policy, "policy_arg": q.policy,
                "seed": q.seed + self.r, "slots": q.slots, "warmup": None}


def assemble(req: Request, runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The replications' worker results (in order) as ``run_replications(..., keep_series="all")`` gives them."""
    from analysis.confidence import aggregate

    first = runs[0]["summary"]
    metrics = [k for k in first if k not in _HEADER]
    summaries = [{"seed": req.seed + i, **{k: run["summary"][k] for k in metrics}} for i, run in enumerate(runs)]
    out: dict[str, Any] = {"scenario": first["scenario"], "policy": req.policy, "predictor": first["predictor"],
                           "slots": req.slots, "seed": req.seed}
    agg = aggregate([{k: v for k, v in s.items() if k != "seed"} for s in summaries])
    agg["replications"] = summaries
    out.update(agg)
    out["n_replications"] = req.replications
    out["_curves"] = {k: np.stack([np.asarray(run["series"][k]) for run in runs]) for k in runs[0]["series"]}
    return out


def run_ahead(agents: list, requests: list[Request], out_dir: Path, backend=None,
              progress: Progress | None = None) -> None:
    """Train ``agents`` (:class:`analysis.sweep.training.AgentSpec`) that are not trained and compute every
    request not cached yet, on ``backend`` (default: in this process), one scheduler for both."""
    from desim_uav.errors import DesimError
    from paper_figures.agent_cache import train_all

    pending = [q for q in {q.stem: q for q in requests}.values() if _read(out_dir, q) is None]
    reps = [_Replication(q, r) for q in pending for r in range(q.replications)]
    got: dict[str, dict[int, dict]] = {q.stem: {} for q in pending}
    failures: list[str] = []

    def done(rep: _Replication, res: dict, tries: int) -> None:
        got[rep.req.stem][rep.r] = res
        if len(got[rep.req.stem]) == rep.req.replications:
            runs = [got[rep.req.stem][i] for i in range(rep.req.replications)]
            _write(out_dir, rep.req, assemble(rep.req, runs))
            del got[rep.req.stem]

    def failed(rep: _Replication, res: dict, tries: int) -> None:
        failures.append(f"{rep.req.key} seed {rep.req.seed + rep.r}: {res.get('message') or 'unknown error'}")

    train_all(agents, out_dir, backend, progress, runs=reps, run_label=EVAL_LABEL,
              run_task=lambda rep, files: rep.task(files), done=done, failed=failed)
    if failures:
        raise DesimError(f"{len(failures)} evaluation runs failed, e.g. {failures[0]}")
