"""What a worker does with a task: one run (``desim-uav simulate --json``'s computation) or a stretch of
one agent's training.

:func:`execute` is a pure function of the task. A run's: resolved scenario
TOML, policy, seed, slots, warm-up, and for a learned policy its agent's
weights as bytes. A training's: the agent's scenario, predictor, DQN settings
and the files of its folder so far; it trains in a private temporary folder up
to the first checkpoint after :data:`SEGMENT_S` seconds (or to the end) and
returns every file of the folder, so the driver can write them and hand the
next stretch to any worker (the result is the same bytes as one uninterrupted
training: :func:`policies.dqn.train.train` resumes exactly). It never touches
the results store: the driver writes the files, so workers need no shared
disk. It never raises either: a failure comes back as ``{"error":
traceback}``, the same way from every backend.
"""

from __future__ import annotations

import os
import socket
import tempfile
import time
import tomllib
import traceback
from pathlib import Path
from typing import Any

#: a training task returns at its first checkpoint after this many seconds, so a killed sweep loses at
#: most that much of each training in flight, and the driver's copy of the agent stays fresh
SEGMENT_S = 30.0


def execute(task: dict[str, Any]) -> dict[str, Any]:
    """Do ``task``: a run (:meth:`analysis.sweep.spec.RunSpec.task`) or a training stretch
    (:meth:`analysis.sweep.training.AgentSpec.task`, see :func:`train_segment`)."""
    if task.get("kind") == "train":
        return train_segment(task)
    if task.get("kind") == "runs":
        return run_many(task)
    return run(task)


def _failure(key: str, value: str, exc: Exception, t0: float, host: str) -> dict[str, Any]:
    return {
        key: value,
        "error": traceback.format_exc(),
        "message": (f"{type(exc).__name__}: {exc}".splitlines() or [""])[0],
        "wall_s": time.perf_counter() - t0,
        "host": host,
    }


def _write_files(folder: Path, files: dict[str, bytes]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        if Path(name).name != name:
            raise ValueError(f"agent file {name!r} is not a plain file name")
        (folder / name).write_bytes(data)


def train_segment(task: dict[str, Any]) -> dict[str, Any]:
    """Go on training the agent of ``task`` from ``task["files"]``.

    Returns ``{"agent_id", "files", "finished", "step", "wall_s", "host", "versions"}`` (``files``: every
    file of the agent folder, name -> bytes), or a failure as :func:`run` does.
    """
    t0 = time.perf_counter()
    host = f"{socket.gethostname()}:{os.getpid()}"
    try:
        from analysis.sweep.store import versions
        from desim_uav.atomic import is_temporary
        from desim_uav.scenario import load_scenario
        from policies.dqn.config import DqnConfig
        from policies.dqn.train import train

        budget = float(task.get("segment_s", SEGMENT_S))
        with tempfile.TemporaryDirectory(prefix="desim-uav-agent-") as tmp:
            folder = Path(tmp) / "agent"
            _write_files(folder, task["files"])
            sc = load_scenario(tomllib.loads(task["scenario_toml"]))
            started = time.monotonic()
            res = train(sc, task["predictor"], DqnConfig.from_dict(task["config"]), folder,
                        pause=lambda: time.monotonic() - started >= budget)
            files = {p.name: p.read_bytes() for p in sorted(folder.iterdir())
                     if p.is_file() and not is_temporary(p.name)}
        return {
            "agent_id": task["agent_id"],
            "files": files,
            "finished": res.finished,
            "step": res.steps,
            "wall_s": time.perf_counter() - t0,
            "host": host,
            "versions": versions(),
        }
    except Exception as exc:  # noqa: BLE001 - every failure is recorded, the sweep goes on
        return _failure("agent_id", task["agent_id"], exc, t0, host)


def run(task: dict[str, Any]) -> dict[str, Any]:
    """One run of ``task`` (see :meth:`analysis.sweep.spec.RunSpec.task`).

    Returns ``{"run_id", "summary", "series", "wall_s", "host", "versions"}`` where
    ``summary`` is exactly what ``desim-uav simulate --json`` prints for the
    same arguments and ``series`` the per-slot arrays of
    :func:`desim_uav.metrics.series`; or ``{"run_id", "error", "message", "wall_s", "host"}`` (``error`` the
    traceback, ``message`` its one-line gist).
    """
    out = run_many({"kind": "runs", "agent_files": task.get("agent_files"), "tasks": [task]})
    if "error" in out:
        return {"run_id": task["run_id"], **{k: v for k, v in out.items() if k != "run_ids"}}
    return out["results"][0]


def run_many(task: dict[str, Any]) -> dict[str, Any]:
    """Several runs that differ in their seed only (same scenario, policy, slots, warm-up; the scheduler groups a
    learned policy's runs so), side by side when the policy decides for a batch (:mod:`desim_uav.lockstep`):
    ``task["tasks"]`` are their :func:`run` tasks, ``task["agent_files"]`` their agent's weights.

    Returns ``{"results": [what run() returns for each], "host", "versions"}`` (each result its share of the
    wall time), or a failure for all of them, ``{"run_ids", "error", "message", "wall_s", "host"}``.
    """
    t0 = time.perf_counter()
    host = f"{socket.gethostname()}:{os.getpid()}"
    tasks = task["tasks"]
    try:
        from analysis.experiment import run_seeds
        from analysis.sweep.store import versions
        from desim_uav.scenario import load_scenario

        first = tasks[0]
        same = ("scenario_toml", "policy_arg", "slots", "warmup")
        if any(t[k] != first[k] for t in tasks for k in same):
            raise ValueError(f"the runs of one task must share {', '.join(same)}")
        sc = load_scenario(tomllib.loads(first["scenario_toml"]))
        with tempfile.TemporaryDirectory(prefix="desim-uav-policy-") as tmp:
            policy = first["policy_arg"]
            if task.get("agent_files"):  # a learned policy: its agent's folder, sent as bytes
                _write_files(Path(tmp) / "agent", task["agent_files"])
                policy = str(Path(tmp) / "agent")
            outs = run_seeds(sc, policy, first["slots"], [t["seed"] for t in tasks], warmup=first["warmup"])
        share, v = (time.perf_counter() - t0) / len(tasks), versions()
        results = []
        for t, res in zip(tasks, outs, strict=True):
            series = res.pop("_series")
            res["policy"] = t["policy"]
            results.append({"run_id": t["run_id"], "summary": res, "series": series, "wall_s": share, "host": host,
                            "versions": v})
        return {"results": results, "host": host, "versions": v}
    except Exception as exc:  # noqa: BLE001 - every failure is recorded, the sweep goes on
        return _failure("run_ids", [t["run_id"] for t in tasks], exc, t0, host)
