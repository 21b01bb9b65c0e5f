"""Where runs execute: in the driver, in a local process pool, or as Ray tasks.

Every backend runs :func:`analysis.sweep.worker.execute` on a task dict and
hands back its result dict; the driver (:mod:`analysis.sweep.runner`) alone
writes the store. A backend has a ``capacity`` (how many tasks the driver
keeps in flight) and four operations: ``submit``, ``wait`` (the handles
that finished), ``result`` and ``cancel``; ``close`` releases it.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import time
import traceback
from typing import Any

from analysis.sweep.worker import execute
from desim_uav.errors import DesimError

BACKENDS = ("local", "ray")
#: on Ctrl+C, how long a terminated pool worker may take to exit before it is killed
TERMINATE_GRACE_S = 1.0


def _worker_init() -> None:
    """A pool worker leaves SIGINT to the driver: a Ctrl+C reaches the whole process group, and
    the driver alone decides what happens to the runs in flight (it terminates the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class InProcess:
    """``--jobs 1``: each run executes in the driver when the driver waits for it."""

    name = "local"
    capacity = 1

    def __init__(self) -> None:
        self._results: dict[int, dict[str, Any]] = {}
        self._tasks: dict[int, dict[str, Any]] = {}
        self._next = 0

    def submit(self, task: dict[str, Any]) -> int:
        self._next += 1
        self._tasks[self._next] = task
        return self._next

    def wait(self, handles: list[int]) -> list[int]:
        h = handles[0]
        self._results[h] = execute(self._tasks.pop(h))
        return [h]

    def result(self, handle: int) -> dict[str, Any]:
        return self._results.pop(handle)

    def cancel(self, handles: list[int]) -> None:
        for h in handles:
            self._tasks.pop(h, None)

    def close(self) -> None:
        pass


class LocalPool:
    """``--jobs N``: a :class:`~concurrent.futures.ProcessPoolExecutor` of N workers.

    Workers start with ``forkserver`` (``spawn`` where that is missing), never
    ``fork``: a forked copy of a driver that has loaded torch can hang. They
    ignore SIGINT; on Ctrl+C the driver terminates them, and kills any that has
    not exited after :data:`TERMINATE_GRACE_S`, so the interrupt never waits on a run.
    """

    name = "local"

    def __init__(self, jobs: int) -> None:
        self.capacity = 2 * jobs
        self._jobs = jobs
        methods = multiprocessing.get_all_start_methods()
        self._ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
        self._pool = self._new_pool()
        self._cancelled = False

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(max_workers=self._jobs, mp_context=self._ctx, initializer=_worker_init)

    def submit(self, task: dict[str, Any]) -> cf.Future:
        try:
            return self._pool.submit(execute, task)
        except cf.process.BrokenProcessPool:  # a worker died (killed, out of memory): start afresh
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._new_pool()
            return self._pool.submit(execute, task)

    def wait(self, handles: list[cf.Future]) -> list[cf.Future]:
        done, _ = cf.wait(handles, return_when=cf.FIRST_COMPLETED)
        return list(done)

    def result(self, handle: cf.Future) -> dict[str, Any]:
        try:
            return handle.result()
        except Exception:  # noqa: BLE001 - the worker process itself failed
            return {"error": traceback.format_exc(), "wall_s": 0.0, "host": None}

    def cancel(self, handles: list[cf.Future]) -> None:
        """Drop the queued runs and stop the running ones now (their results are lost, nothing else)."""
        for h in handles:
            h.cancel()
        workers = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for w in workers:
            w.terminate()
        deadline = time.monotonic() + TERMINATE_GRACE_S
        for w in workers:
            w.join(max(0.0, deadline - time.monotonic()))
            if w.is_alive():
                w.kill()
                w.join(TERMINATE_GRACE_S)
        self._cancelled = True

    def close(self) -> None:
        # after cancel() the workers are gone: waiting would only wait on the pool's own thread
        self._pool.shutdown(wait=not self._cancelled, cancel_futures=True)


class RayTasks:
    """``--backend ray``: one Ray task (1 CPU) per run.

    ``address`` joins a running cluster (``ray.init(address=...)``); without it
    a local Ray instance with ``jobs`` CPUs starts and stops with the sweep.
    If Ray is already initialised in this process it is used and left running.
    """

    name = "ray"

    def __init__(self, jobs: int, address: str | None) -> None:
        try:
            import ray
        except ImportError:
            raise DesimError('--backend ray needs Ray: pip install -e ".[ray]"') from None
        self._ray = ray
        self._owned = not ray.is_initialized()
        if self._owned:
            os.environ.setdefault("RAY_DISABLE_USAGE_STATS", "1")
            kwargs: dict[str, Any] = {"log_to_driver": False, "configure_logging": False}
            try:
                if address:
                    ray.init(address=address, **kwargs)
                else:
                    ray.init(num_cpus=jobs, include_dashboard=False, **kwargs)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                raise DesimError(f"cannot start or reach Ray ({address or 'local'}): {first}") from None
        cpus = int(ray.cluster_resources().get("CPU", jobs))
        self.capacity = max(2, 2 * cpus)
        self._remote = ray.remote(num_cpus=1, max_retries=0)(execute)

    def submit(self, task: dict[str, Any]):
        return self._remote.remote(task)

    def wait(self, handles: list) -> list:
        done, _ = self._ray.wait(handles, num_returns=1)
        return done

    def result(self, handle) -> dict[str, Any]:
        try:
            return self._ray.get(handle)
        except Exception:  # noqa: BLE001 - the task or its worker died
            return {"error": traceback.format_exc(), "wall_s": 0.0, "host": None}

    def cancel(self, handles: list) -> None:
        for h in handles:
            try:
                self._ray.cancel(h, force=True)
            except Exception:  # noqa: BLE001, S110 - already finished or gone
                pass

    def close(self) -> None:
        if self._owned and self._ray.is_initialized():
            self._ray.shutdown()


def make_backend(name: str, jobs: int, address: str | None = None):
    """The backend ``name`` (see :data:`BACKENDS`) with ``jobs`` local workers."""
    if name not in BACKENDS:
        raise DesimError(f"unknown backend {name!r}; choose one of {', '.join(BACKENDS)}")
    if address and name != "ray":
        raise DesimError("--address needs --backend ray")
    if name == "ray":
        return RayTasks(jobs, address)
    return InProcess() if jobs == 1 else LocalPool(jobs)
