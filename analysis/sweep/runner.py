"""The driver of a sweep: skip finished work, keep a bounded window in flight, record every outcome.

Resume is by content: a run whose ``runs/<id>.npz`` exists is done and never
runs again, an agent whose ``agents/<id>/agent.json`` exists is trained and
never trains again. A run that raises is recorded in ``runs/<id>.error.json``
and the others go on; within one invocation it is tried at most
``1 + retries`` times, and a later invocation tries it again (its attempt
count adds up in the error record).

A learned policy's runs wait for their agent, and nothing else does: the
trainings go first (they are the long tasks), each in stretches of about
:data:`analysis.sweep.worker.SEGMENT_S` seconds that end at a checkpoint; the
driver writes what each stretch returns and hands on the next, and an agent's
runs start as soon as its last stretch is in. A training that raises is retried
like a run; given up on, its runs are recorded as failed with its message.

On Ctrl+C the driver stops submitting, cancels what is in flight and raises
:class:`SweepInterrupted`; every finished run and every returned stretch is
already on disk, so a killed driver loses at most the work in flight.
"""

from __future__ import annotations

import os
import sys
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from analysis.sweep.spec import RunSpec, agents_of
from analysis.sweep.store import PINNED, SweepStore
from analysis.sweep.training import AgentSpec

#: results.csv is rewritten at most this often while the sweep runs (and always at the end)
CSV_EVERY_S = 2.0
#: test hook: with this environment variable set to N, the driver says so on stderr and stops still after
#: N settled tasks (runs and training stretches) until it is signalled, so the kill/interrupt tests hit a
#: sweep mid-way whatever the load
PAUSE_ENV = "DESIM_UAV_SWEEP_PAUSE_AFTER"
#: test hook: the seconds of a training stretch (default :data:`analysis.sweep.worker.SEGMENT_S`); 0 ends
#: every stretch at its first checkpoint
SEGMENT_ENV = "DESIM_UAV_TRAIN_SEGMENT_S"

TRAIN, RUN = "train", "run"


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl+C: the message says what was kept and how to resume."""


@dataclass
class Outcome:
    done: int  #: finished in this invocation
    failed: int  #: gave up on in this invocation
    skipped: int  #: already finished before
    total: int
    wall_s: float
    trained: int = 0  #: agents whose training finished in this invocation
    agents: int = 0  #: agents the plan has
    train_steps: int = 0  #: training steps taken in this invocation (a resumed agent's from its checkpoint)


def version_mismatch(worker: dict[str, Any] | None, driver: dict[str, Any]) -> str | None:
    if worker is None:
        return None
    diff = [f"{k} {worker.get(k)} (driver {driver.get(k)})" for k in PINNED if worker.get(k) != driver.get(k)]
    if not diff:
        return None
    return "worker versions differ from the manifest's: " + ", ".join(diff) + "; install the manifest's versions on every worker"


#: ``progress(kind, done, total)``: kind is "run" (runs settled) or "train" (training steps of the agents to train)
Progress = Callable[[str, int, int], None]


class Sweep:
    """One invocation over ``plan``: ``todo`` are the runs not finished yet, ``to_train`` the agents they
    need that are not trained yet."""

    def __init__(self, plan: list[RunSpec], store: SweepStore, backend, retries: int = 1) -> None:
        self.plan = plan
        self.store = store
        self.backend = backend
        self.retries = retries
        self.todo = [r for r in plan if not store.is_done(r.run_id)]
        self.agents = agents_of(plan)
        self.to_train = [a for a in agents_of(self.todo).values() if not store.is_trained(a.agent_id)]

    @property
    def train_steps(self) -> int:
        """The training steps of :attr:`to_train` (a progress bar's total)."""
        return sum(a.steps for a in self.to_train)

    def run(self, progress: Progress | None = None) -> Outcome:
        """Execute ``todo`` (training what it needs first)."""
        t0 = time.perf_counter()
        store, backend = self.store, self.backend
        driver_versions = store.manifest()["versions"]
        records = store.records()
        segment = os.environ.get(SEGMENT_ENV)
        queue: deque[tuple[str, Any, int]] = deque((TRAIN, a, 0) for a in self.to_train)
        waiting: dict[str, list[RunSpec]] = {a.agent_id: [] for a in self.to_train}
        for r in self.todo:
            if r.agent_id in waiting:
                waiting[r.agent_id].append(r)
            else:
                queue.append((RUN, r, 0))
        steps = {a.agent_id: self._resume_step(a) for a in self.to_train}
        first = sum(steps.values())
        pause_after = int(os.environ.get(PAUSE_ENV, "0") or 0)
        inflight: dict[Any, tuple[str, Any, int]] = {}
        done = failed = trained = settled = 0
        last_csv = time.monotonic()

        def tell(kind: str) -> None:
            if progress is None:
                return
            if kind == TRAIN:
                progress(TRAIN, sum(steps.values()), self.train_steps)
            else:
                progress(RUN, done + failed, len(self.todo))

        def give_up(run: RunSpec, res: dict[str, Any], tries: int) -> None:
            nonlocal failed
            store.write_error(run, res, self._attempts(run) + tries + 1, backend.name)
            failed += 1

        try:
            while queue or inflight:
                while queue and len(inflight) < backend.capacity:
                    kind, item, tries = queue.popleft()
                    if kind == TRAIN:
                        task = item.task(store.agent_files(item.agent_id))
                        if segment is not None:
                            task["segment_s"] = float(segment)
                    else:
                        task = item.task(store.policy_files(item.agent_id) if item.agent else None)
                    inflight[backend.submit(task)] = (kind, item, tries)
                for handle in backend.wait(list(inflight)):
                    kind, item, tries = inflight.pop(handle)
                    res = backend.result(handle)
                    if "error" not in res and (why := version_mismatch(res.get("versions"), driver_versions)):
                        res = {"error": why, "host": res.get("host")}
                    settled += 1
                    if kind == TRAIN:
                        agent: AgentSpec = item
                        if "error" not in res:
                            steps[agent.agent_id] = min(int(res["step"]), agent.steps)
                            if store.write_agent(agent, res, tries + 1, backend.name):
                                trained += 1
                                queue.extendleft((RUN, r, 0) for r in reversed(waiting.pop(agent.agent_id)))
                            else:
                                queue.appendleft((TRAIN, agent, 0))  # the next stretch, at once
                            tell(TRAIN)
                        elif tries < self.retries:
                            queue.appendleft((TRAIN, agent, tries + 1))
                        else:
                            store.write_agent_error(agent, res, self._agent_attempts(agent) + tries + 1, backend.name)
                            why = res.get("message") or "unknown error"
                            for run in waiting.pop(agent.agent_id):
                                give_up(run, {"error": f"its agent {agent.agent_id} failed to train: {why}\n"
                                                       f"{res['error']}",
                                              "message": f"its agent {agent.agent_id} failed to train: {why}",
                                              "host": res.get("host")}, 0)
                            tell(RUN)
                    elif "error" not in res:
                        records.append(store.write_result(item, res, self._attempts(item) + tries + 1, backend.name))
                        done += 1
                        tell(RUN)
                    elif tries < self.retries:
                        queue.append((RUN, item, tries + 1))
                        continue
                    else:
                        give_up(item, res, tries)
                        tell(RUN)
                    if pause_after and settled >= pause_after:
                        sys.stderr.write(f"{PAUSE_ENV}: paused after {settled} tasks\n")
                        sys.stderr.flush()
                        while True:  # until a signal (the test hook above)
                            time.sleep(3600)
                    if time.monotonic() - last_csv > CSV_EVERY_S:
                        store.write_csv(records)
                        last_csv = time.monotonic()
        except KeyboardInterrupt:
            backend.cancel(list(inflight))
            # from the files, not the in-memory list and counts: the interrupt may land between a run's
            # file being written and its record being appended, or its count
            store.write_csv()
            kept = sum(store.is_done(r.run_id) for r in self.todo)
            agents = ""
            if self.to_train:
                states = [store.agent_state(a.agent_id) for a in self.to_train]
                part = sum(s == "training" for s in states)
                agents = (f"; {sum(s == 'trained' for s in states)} of {len(self.to_train)} agents trained, "
                          f"{part} part-trained (they go on from their last checkpoint)")
            raise SweepInterrupted(
                f"interrupted: {kept} runs finished and kept, {len(self.todo) - kept} not run{agents}; "
                "rerun the same command to resume"
            ) from None
        finally:
            backend.close()
        store.write_csv(records)
        return Outcome(done, failed, len(self.plan) - len(self.todo), len(self.plan), time.perf_counter() - t0,
                       trained, len(self.agents), sum(steps.values()) - first)

    def _attempts(self, run: RunSpec) -> int:
        """Attempts made by earlier invocations (from the error record, if any)."""
        err = self.store.error(run.run_id)
        return int(err.get("attempts", 0)) if err else 0

    def _resume_step(self, agent: AgentSpec) -> int:
        """The step a training goes on from: its checkpoint's (the log's rows up to it)."""
        if self.store.agent_state(agent.agent_id) != "training":
            return 0
        return min(self.store.agent_progress(agent.agent_id)["step"], agent.steps)

    def _agent_attempts(self, agent: AgentSpec) -> int:
        err = self.store.agent_error(agent.agent_id)
        return int(err.get("attempts", 0)) if err else 0


def open_sweep(
    spec_path: str,
    out: str,
    *,
    backend: str = "local",
    jobs: int = 1,
    address: str | None = None,
    force: bool = False,
    retries: int = 1,
) -> tuple[Sweep, list[str]]:
    """Validate the spec, open (or create) the store, start the backend; returns the sweep and notes.

    The backend starts last, so a bad spec or a refused store costs nothing.
    """
    from analysis.sweep.backends import make_backend
    from analysis.sweep.spec import expand, load_spec

    if address and backend != "ray":
        from desim_uav.errors import DesimError

        raise DesimError("--address needs --backend ray")
    spec = load_spec(spec_path)
    plan = expand(spec)
    store = SweepStore(out)
    notes = store.open(spec, plan, str(spec_path), force=force)
    return Sweep(plan, store, make_backend(backend, jobs, address), retries), notes
