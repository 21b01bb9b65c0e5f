"""The driver of a sweep: skip finished runs, keep a bounded window in flight, record every outcome.

Resume is by content: a run whose ``runs/<id>.npz`` exists is done and never
runs again. A run that raises is recorded in ``runs/<id>.error.json`` and the
others go on; within one invocation it is tried at most ``1 + retries``
times, and a later invocation tries it again (its attempt count adds up in
the error record). On Ctrl+C the driver stops submitting, cancels what is in
flight and raises :class:`SweepInterrupted`; every finished run is already
on disk, so a killed driver loses at most the runs in flight.
"""

from __future__ import annotations

import os
import sys
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from analysis.sweep.spec import RunSpec
from analysis.sweep.store import PINNED, SweepStore

#: results.csv is rewritten at most this often while the sweep runs (and always at the end)
CSV_EVERY_S = 2.0
#: test hook: with this environment variable set to N, the driver says so on stderr and stops still after
#: N settled runs until it is signalled, so the kill/interrupt tests hit a sweep mid-way whatever the load
PAUSE_ENV = "DESIM_UAV_SWEEP_PAUSE_AFTER"


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl+C: the message says what was kept and how to resume."""


@dataclass
class Outcome:
    done: int  #: finished in this invocation
    failed: int  #: gave up on in this invocation
    skipped: int  #: already finished before
    total: int
    wall_s: float


def version_mismatch(worker: dict[str, Any] | None, driver: dict[str, Any]) -> str | None:
    if worker is None:
        return None
    diff = [f"{k} {worker.get(k)} (driver {driver.get(k)})" for k in PINNED if worker.get(k) != driver.get(k)]
    if not diff:
        return None
    return "worker versions differ from the manifest's: " + ", ".join(diff) + "; install the manifest's versions on every worker"


class Sweep:
    """One invocation over ``plan``: ``todo`` are the runs not finished yet."""

    def __init__(self, plan: list[RunSpec], store: SweepStore, backend, retries: int = 1) -> None:
        self.plan = plan
        self.store = store
        self.backend = backend
        self.retries = retries
        self.todo = [r for r in plan if not store.is_done(r.run_id)]

    def run(self, progress: Callable[[int], None] | None = None) -> Outcome:
        """Execute ``todo``; ``progress(n)`` gets the number of runs settled (done or failed) so far."""
        t0 = time.perf_counter()
        store, backend = self.store, self.backend
        driver_versions = store.manifest()["versions"]
        records = store.records()
        queue = deque((run, 0) for run in self.todo)
        pause_after = int(os.environ.get(PAUSE_ENV, "0") or 0)
        inflight: dict[Any, tuple[RunSpec, int]] = {}
        done = failed = 0
        last_csv = time.monotonic()
        try:
            while queue or inflight:
                while queue and len(inflight) < backend.capacity:
                    run, tries = queue.popleft()
                    inflight[backend.submit(run.task())] = (run, tries)
                for handle in backend.wait(list(inflight)):
                    run, tries = inflight.pop(handle)
                    res = backend.result(handle)
                    if "error" not in res and (why := version_mismatch(res.get("versions"), driver_versions)):
                        res = {"error": why, "host": res.get("host")}
                    if "error" not in res:
                        records.append(store.write_result(run, res, self._attempts(run) + tries + 1, backend.name))
                        done += 1
                    elif tries < self.retries:
                        queue.append((run, tries + 1))
                        continue
                    else:
                        store.write_error(run, res, self._attempts(run) + tries + 1, backend.name)
                        failed += 1
                    if progress:
                        progress(done + failed)
                    if pause_after and done + failed >= pause_after:
                        sys.stderr.write(f"{PAUSE_ENV}: paused after {done + failed} runs\n")
                        sys.stderr.flush()
                        while True:  # until a signal (the test hook above)
                            time.sleep(3600)
                    if time.monotonic() - last_csv > CSV_EVERY_S:
                        store.write_csv(records)
                        last_csv = time.monotonic()
        except KeyboardInterrupt:
            backend.cancel(list(inflight))
            # from the files, not the in-memory list and counts: the interrupt may land between a run's
            # file being written and its record being appended
            store.write_csv()
            kept = sum(store.is_done(r.run_id) for r in self.todo)  # the interrupt may land between a
            # run's file and the count
            raise SweepInterrupted(
                f"interrupted: {kept} runs finished and kept, {len(self.todo) - kept} not run; "
                "rerun the same command to resume"
            ) from None
        finally:
            backend.close()
        store.write_csv(records)
        return Outcome(done, failed, len(self.plan) - len(self.todo), len(self.plan), time.perf_counter() - t0)

    def _attempts(self, run: RunSpec) -> int:
        """Attempts made by earlier invocations (from the error record, if any)."""
        err = self.store.error(run.run_id)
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
