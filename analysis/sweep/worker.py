"""What a worker does with one run: the same computation as ``desim-uav simulate --json``.

:func:`execute` is a pure function of the task (resolved scenario TOML,
policy, seed, slots, warm-up). It never touches the results store: the driver
writes the files, so workers need no shared disk. It never raises either: a
failure comes back as ``{"error": traceback}``, the same way from every
backend.
"""

from __future__ import annotations

import os
import socket
import time
import tomllib
import traceback
from typing import Any


def execute(task: dict[str, Any]) -> dict[str, Any]:
    """Run ``task`` (see :meth:`analysis.sweep.spec.RunSpec.task`).

    Returns ``{"run_id", "summary", "series", "wall_s", "host", "versions"}`` where
    ``summary`` is exactly what ``desim-uav simulate --json`` prints for the
    same arguments and ``series`` the per-slot arrays of
    :func:`desim_uav.metrics.series`; or ``{"run_id", "error", "message", "wall_s", "host"}`` (``error`` the
    traceback, ``message`` its one-line gist).
    """
    t0 = time.perf_counter()
    host = f"{socket.gethostname()}:{os.getpid()}"
    try:
        from analysis.experiment import run_replications
        from analysis.sweep.store import versions
        from desim_uav.scenario import load_scenario

        sc = load_scenario(tomllib.loads(task["scenario_toml"]))
        res = run_replications(
            sc, task["policy_arg"], task["slots"], task["seed"], 1, keep_series="first", warmup=task["warmup"]
        )
        series = res.pop("_series")
        res["policy"] = task["policy"]
        return {
            "run_id": task["run_id"],
            "summary": res,
            "series": series,
            "wall_s": time.perf_counter() - t0,
            "host": host,
            "versions": versions(),
        }
    except Exception as exc:  # noqa: BLE001 - every failure is recorded, the sweep goes on
        return {
            "run_id": task["run_id"],
            "error": traceback.format_exc(),
            "message": (f"{type(exc).__name__}: {exc}".splitlines() or [""])[0],
            "wall_s": time.perf_counter() - t0,
            "host": host,
        }
