"""One scheduler for trainings and runs, on every backend; the sweeps and the figures both use it.

The trainings go first (they are the long tasks), each in stretches of about
:data:`analysis.sweep.worker.SEGMENT_S` seconds that end at a checkpoint: the
driver writes what each stretch returns into the :class:`AgentStore` and hands
on the next at once. A run that needs an agent waits for it, and nothing else
does: an agent's runs start as soon as its last stretch is in, those that differ in their
seed only as one task (up to ten, run side by side: :mod:`desim_uav.lockstep`). A task that
raises is retried up to ``retries`` times in this invocation; a training given
up on fails its runs with its message. On Ctrl+C the scheduler cancels what is
in flight and lets the KeyboardInterrupt through: everything settled is
already on disk.
"""

from __future__ import annotations

import os
import sys
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from analysis.sweep.agents import TRAINING, AgentStore
from analysis.sweep.store import PINNED
from analysis.sweep.training import AgentSpec

#: test hook: with this environment variable set to N, the driver says so on stderr and stops still after
#: N settled tasks (runs and training stretches) until it is signalled, so the kill/interrupt tests hit a
#: sweep mid-way whatever the load
PAUSE_ENV = "DESIM_UAV_SWEEP_PAUSE_AFTER"
#: test hook: the seconds of a training stretch (default :data:`analysis.sweep.worker.SEGMENT_S`); 0 ends
#: every stretch at its first checkpoint
SEGMENT_ENV = "DESIM_UAV_TRAIN_SEGMENT_S"
TRAIN, RUN = "train", "run"

#: ``progress(kind, done, total)``: kind is "run" (runs settled) or "train" (training steps of the agents to train)
Progress = Callable[[str, int, int], None]


def version_mismatch(worker: dict[str, Any] | None, driver: dict[str, Any]) -> str | None:
    if worker is None:
        return None
    diff = [f"{k} {worker.get(k)} (driver {driver.get(k)})" for k in PINNED if worker.get(k) != driver.get(k)]
    if not diff:
        return None
    return "worker versions differ from the manifest's: " + ", ".join(diff) + "; install the manifest's versions on every worker"


@dataclass
class Tally:
    done: int = 0  #: runs finished
    failed: int = 0  #: runs given up on
    trained: int = 0  #: agents whose training finished
    train_steps: int = 0  #: training steps taken (a resumed agent's from its checkpoint)


class Scheduler:
    """Trainings into ``agents`` and runs, on ``backend``; ``versions`` are the driver's (:data:`PINNED`)."""

    def __init__(self, agents: AgentStore, backend, versions: dict[str, Any], retries: int = 1) -> None:
        self.agents = agents
        self.backend = backend
        self.versions = versions
        self.retries = retries

    def resume_step(self, agent: AgentSpec) -> int:
        """The step a training goes on from: its checkpoint's (the log's rows up to it)."""
        if self.agents.state(agent.agent_id) != TRAINING:
            return 0
        return min(self.agents.progress(agent.agent_id)["step"], agent.steps)

    def run(self, trainings: list[AgentSpec], runs: list[Any], *, run_task: Callable[[Any, dict | None], dict],
            done: Callable[[Any, dict, int], None], failed: Callable[[Any, dict, int], None],
            progress: Progress | None = None, tick: Callable[[], None] | None = None) -> Tally:
        """Train ``trainings`` and execute ``runs`` (items with ``agent_id``, None for no agent).

        ``run_task(run, policy_files)`` builds a run's task; ``done(run, result, tries)`` and
        ``failed(run, result, tries)`` record it (``tries``: earlier attempts in this invocation);
        ``tick()`` is called after every settled task. The backend is closed on the way out.
        """
        store, backend, tally = self.agents, self.backend, Tally()
        segment = os.environ.get(SEGMENT_ENV)
        pause_after = int(os.environ.get(PAUSE_ENV, "0") or 0)
        queue: deque[tuple[str, Any, int]] = deque((TRAIN, a, 0) for a in trainings)
        waiting: dict[str, list[Any]] = {a.agent_id: [] for a in trainings}
        ready: list[Any] = []
        for r in runs:
            (waiting[r.agent_id] if r.agent_id in waiting else ready).append(r)
        queue.extend((RUN, batch, 0) for batch in _batches(ready, run_task))
        steps = {a.agent_id: self.resume_step(a) for a in trainings}
        first = sum(steps.values())
        total_steps = sum(a.steps for a in trainings)
        inflight: dict[Any, tuple[str, Any, int]] = {}
        settled = 0

        def tell(kind: str) -> None:
            if progress is not None:
                progress(kind, *((sum(steps.values()), total_steps) if kind == TRAIN
                                 else (tally.done + tally.failed, len(runs))))

        try:
            while queue or inflight:
                while queue and len(inflight) < backend.capacity:
                    kind, item, tries = queue.popleft()
                    if kind == TRAIN:
                        task = item.task(store.files(item.agent_id))
                        if segment is not None:
                            task["segment_s"] = float(segment)
                    else:  # a batch of runs (one, or a learned policy's runs that differ in their seed only)
                        agent = item[0].agent_id
                        files = store.policy_files(agent) if agent else None
                        task = (run_task(item[0], files) if len(item) == 1 else
                                {"kind": "runs", "agent_files": files, "tasks": [run_task(r, None) for r in item]})
                    inflight[backend.submit(task)] = (kind, item, tries)
                for handle in backend.wait(list(inflight)):
                    kind, item, tries = inflight.pop(handle)
                    res = backend.result(handle)
                    if "error" not in res and (why := version_mismatch(res.get("versions"), self.versions)):
                        res = {"error": why, "host": res.get("host")}
                    settled += 1
                    if kind == TRAIN:
                        self._settle_training(item, res, tries, queue, waiting, steps, tally, run_task, failed)
                        tell(TRAIN)
                        tell(RUN)
                    else:
                        results = res["results"] if "results" in res else [res] * len(item)
                        for run, one in zip(item, results, strict=True):
                            if "error" not in one:
                                done(run, one, tries)
                                tally.done += 1
                            elif tries < self.retries:
                                queue.append((RUN, [run], tries + 1))  # alone: one bad run does not sink a batch
                                continue
                            else:
                                failed(run, one, tries)
                                tally.failed += 1
                            tell(RUN)
                    if pause_after and settled >= pause_after:
                        sys.stderr.write(f"{PAUSE_ENV}: paused after {settled} tasks\n")
                        sys.stderr.flush()
                        while True:  # until a signal (the test hook above)
                            time.sleep(3600)
                    if tick is not None:
                        tick()
        except KeyboardInterrupt:
            backend.cancel(list(inflight))
            raise
        finally:
            backend.close()
            tally.train_steps = sum(steps.values()) - first
        return tally

    def _settle_training(self, agent: AgentSpec, res: dict, tries: int, queue, waiting, steps, tally: Tally,
                         run_task, failed) -> None:
        store, backend = self.agents, self.backend
        if "error" not in res:
            steps[agent.agent_id] = min(int(res["step"]), agent.steps)
            if store.write(agent, res, tries + 1, backend.name):
                tally.trained += 1
                queue.extendleft((RUN, b, 0) for b in reversed(_batches(waiting.pop(agent.agent_id), run_task)))
            else:
                queue.appendleft((TRAIN, agent, 0))  # the next stretch, at once
        elif tries < self.retries:
            queue.appendleft((TRAIN, agent, tries + 1))
        else:
            err = store.error(agent.agent_id)
            store.write_error(agent, res, (int(err.get("attempts", 0)) if err else 0) + tries + 1, backend.name)
            why = f"its agent {agent.agent_id} failed to train: {res.get('message') or 'unknown error'}"
            for run in waiting.pop(agent.agent_id):
                failed(run, {"error": f"{why}\n{res['error']}", "message": why, "host": res.get("host")}, 0)
                tally.failed += 1


def _batches(runs: list[Any], run_task: Callable[[Any, dict | None], dict]) -> list[list[Any]]:
    """``runs`` in the order given, as tasks: a learned policy's runs that differ in their seed only go together,
    up to :data:`desim_uav.lockstep.MAX_BATCH` (its decisions batched across them, the same results); every
    other run alone."""
    from desim_uav.lockstep import MAX_BATCH

    groups: dict[tuple, list[Any]] = {}
    out: list[list[Any]] = []
    for r in runs:
        if r.agent_id is None:
            out.append([r])
            continue
        t = run_task(r, None)
        key = (r.agent_id, t["scenario_toml"], t["policy_arg"], t["slots"], t["warmup"])
        if key not in groups:
            groups[key] = []
            out.append(groups[key])
        groups[key].append(r)
        if len(groups[key]) == MAX_BATCH:
            del groups[key]  # full: the next such run starts a new batch
    return out
