"""Time the simulator against the naive SimPy model (:mod:`desim_uav.bench.naive`).

>>> from analysis.bench import bench
>>> bench("paper", "greedy", slots=20000)   # doctest: +SKIP
{'scenario': 'paper', 'policy': 'greedy', 'slots': 20000, 'slots_per_s': ..., ...}

Both models feed the policy the stationary predictor (the naive model has no
other), so a policy whose default is the FA is timed without it.
Each repeat times one whole replication with ``time.perf_counter``: building
the world, running every slot and summarising the record (the metrics of
:func:`desim_uav.metrics.summarize` when that module is importable). The best
of the repeats is kept, and main and naive repeats alternate so that a noisy
neighbour slows both alike. Both models run the same policy class, so its
cost sits on both sides of the ratio; the time inside its ``predict`` is
measured too, and ``ratio_without_policy`` compares the two simulators alone.
Numbers are for reading, never for asserting.
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from typing import Any

from desim_uav.bench.naive import simulate_naive
from desim_uav.metrics import summarize
from desim_uav.scenario import load_scenario
from desim_uav.simulation import simulate
from desim_uav.world import build_world
from policies import make_policy


def _best_time(fn: Callable[[], Any], results: list[tuple[float, float]]) -> None:
    """Append (wall time of ``fn()``, time spent inside the policy it ran)."""
    t0 = time.perf_counter()
    inside = fn()
    results.append((time.perf_counter() - t0, inside))


def _timed_policy(name: str) -> tuple[Any, list[float]]:
    """A fresh policy whose ``predict`` adds its own wall time to the returned one-element list."""
    policy = make_policy(name)
    predict, clock, inside = policy.predict, time.perf_counter, [0.0]

    def timed(observation, *args, **kwargs):
        t0 = clock()
        out = predict(observation, *args, **kwargs)
        inside[0] += clock() - t0
        return out

    policy.predict = timed
    return policy, inside


def bench(
    scenario: Any,
    policy_name: str,
    slots: int,
    seed: int = 0,
    repeats: int = 3,
    reference: bool = True,
    naive_slots: int | None = None,
) -> dict[str, Any]:
    """Slots per second of the simulator (and of the naive model when ``reference``).

    Parameters
    ----------
    scenario : anything :func:`desim_uav.scenario.load_scenario` takes.
    policy_name : a registry name.
    slots : slots per replication of the simulator.
    seed : run seed.
    repeats : replications timed per model; the fastest counts.
    reference : also time the naive model and report the ratio.
    naive_slots : slots per naive replication (default ``slots``).

    Returns
    -------
    dict (JSON-able) with ``scenario``, ``policy``, ``slots``, ``D``, ``U``,
    ``K``, ``slots_per_s``, ``us_per_slot``, ``us_per_slot_per_du``,
    ``policy_us_per_slot`` (the time inside the policy's ``predict``), and with
    ``reference`` also ``naive_slots``, ``naive_slots_per_s``,
    ``naive_policy_us_per_slot``, ``ratio`` (simulator over naive) and
    ``ratio_without_policy`` (the same with each model's time inside the
    policy taken out: the two simulators alone; ``None`` otherwise).
    """
    sc = load_scenario(scenario)
    world = build_world(sc, seed)
    D, U, K = world.n_devices, world.n_uavs, world.n_events
    n_naive = slots if naive_slots is None else int(naive_slots)

    def main() -> float:  # fed as the naive model feeds it: the stationary law, whatever the policy's default
        policy, inside = _timed_policy(policy_name)
        summarize(simulate(world, policy, slots=slots, predictor="stationary"))
        return inside[0]

    def naive() -> float:
        policy, inside = _timed_policy(policy_name)
        summarize(simulate_naive(world, policy, n_naive))
        return inside[0]

    main_t: list[tuple[float, float]] = []
    naive_t: list[tuple[float, float]] = []
    for _ in range(max(1, repeats)):
        _best_time(main, main_t)
        if reference:
            _best_time(naive, naive_t)
    best, best_policy = min(main_t)
    rate = slots / best
    us = 1e6 / rate
    out: dict[str, Any] = {
        "scenario": sc.name,
        "policy": policy_name,
        "slots": int(slots),
        "seed": int(seed),
        "repeats": int(repeats),
        "D": D,
        "U": U,
        "K": K,
        "slots_per_s": rate,
        "us_per_slot": us,
        "us_per_slot_per_du": us / (D * U),
        "policy_us_per_slot": 1e6 * best_policy / slots,
        "naive_slots": n_naive if reference else None,
        "naive_slots_per_s": None,
        "naive_policy_us_per_slot": None,
        "ratio": None,
        "ratio_without_policy": None,
        "python": platform.python_version(),
    }
    if reference:
        naive_best, naive_policy = min(naive_t)
        naive_rate = n_naive / naive_best
        out["naive_slots_per_s"] = naive_rate
        out["naive_policy_us_per_slot"] = 1e6 * naive_policy / n_naive
        out["ratio"] = rate / naive_rate
        out["ratio_without_policy"] = (1e6 / naive_rate - out["naive_policy_us_per_slot"]) / (us - out["policy_us_per_slot"])
    return out
