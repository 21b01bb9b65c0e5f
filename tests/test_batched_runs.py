"""A learned policy's sweep and figure runs as batched tasks: grouped by the scheduler, run side by side by the
worker, with the results of one run at a time."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("gymnasium")

from analysis.sweep import worker  # noqa: E402
from analysis.sweep.scheduler import _batches  # noqa: E402
from desim_uav.lockstep import MAX_BATCH  # noqa: E402
from desim_uav.scenario import dump_toml, preset  # noqa: E402
from policies.dqn.config import DqnConfig  # noqa: E402
from policies.dqn.train import train  # noqa: E402

SMALL = {"grid.cells": 7, "devices.count": 5}


@dataclass(frozen=True)
class _Run:
    name: str
    agent_id: str | None
    slots: int = 100

    def task(self, files):
        return {"kind": "run", "agent_files": files, "run_id": self.name, "scenario_toml": "s", "policy": "p",
                "policy_arg": "p", "seed": 0, "slots": self.slots, "warmup": None}


def test_a_learned_policys_runs_go_together_up_to_the_batch_size_and_others_alone():
    runs = ([_Run(f"a{i}", "A") for i in range(MAX_BATCH + 2)] + [_Run("g0", None), _Run("g1", None)]
            + [_Run("b0", "B"), _Run("a-long", "A", slots=200), _Run("b1", "B")])
    got = [[r.name for r in b] for b in _batches(runs, lambda r, files: r.task(files))]
    assert got == [[f"a{i}" for i in range(MAX_BATCH)], [f"a{MAX_BATCH}", f"a{MAX_BATCH + 1}"], ["g0"], ["g1"],
                   ["b0", "b1"], ["a-long"]]
    assert sorted(r.name for b in _batches(runs, lambda r, f: r.task(f)) for r in b) == sorted(r.name for r in runs)


def test_a_batched_task_gives_each_run_what_it_gives_alone(tmp_path):
    sc = preset("paper").override(SMALL)
    run = tmp_path / "agent"
    train(sc, "fa", DqnConfig.from_recipe("tuned", total_timesteps=1200, update={"learning_starts": 200}, eval=None), run)
    files = {p.name: p.read_bytes() for p in run.iterdir() if p.name in ("policy.pt", "config.json", "scenario.toml")}
    tasks = [{"kind": "run", "agent_files": None, "run_id": f"r{s}", "scenario_toml": dump_toml(sc, with_docs=False),
              "policy": "drl@fa", "policy_arg": "drl@fa", "seed": s, "slots": 120, "warmup": None} for s in (3, 4, 5)]
    together = worker.execute({"kind": "runs", "agent_files": files, "tasks": tasks})
    assert "error" not in together, together.get("error")
    for task, res in zip(tasks, together["results"], strict=True):
        alone = worker.execute({**task, "agent_files": files})
        assert res["run_id"] == alone["run_id"] == task["run_id"]
        assert res["summary"] == alone["summary"]
        assert res["summary"]["policy"] == "drl@fa" and res["summary"]["seed"] == task["seed"]
        assert all(np.array_equal(res["series"][k], alone["series"][k]) for k in alone["series"])
    assert together["results"][0]["summary"] != together["results"][1]["summary"]  # the seeds differ


def test_a_batch_that_fails_fails_every_run_with_the_message():
    tasks = [{"kind": "run", "agent_files": None, "run_id": f"r{s}", "scenario_toml": "not toml [", "policy": "x",
              "policy_arg": "x", "seed": s, "slots": 10, "warmup": None} for s in (1, 2)]
    out = worker.execute({"kind": "runs", "agent_files": None, "tasks": tasks})
    assert out["run_ids"] == ["r1", "r2"] and "error" in out and out["message"]
    single = worker.execute(tasks[0])
    assert single["run_id"] == "r1" and "error" in single and "run_ids" not in single
