"""Ergodic metrics of Sec. VI-B, computed from a :class:`~desim_uav.recorder.RunRecord`.

Nothing here runs inside the simulation: every number is derived from the
per-slot arrays after the run. They are the model's definitions of what a run
scores, so the learners (held-out selection, the zeta tuner) and ``analysis``
(replications, confidence intervals, figures) share this one module.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from desim_uav.model.reward import power_in_reward_unit, regret_weight
from desim_uav.recorder import trips_started

#: Summary keys, in the order tables print them.
SUMMARY_METRICS = (
    "ergodic_age",
    "ergodic_power_w",
    "accumulative_regret",
    "mean_reward",
    "deliveries",
    "delivery_ratio",
    "recharge_trips",
    "energy_j",
)


def _cut(record: Any, warmup: int | None) -> int:
    w = record.meta.get("warmup", 0) if warmup is None else warmup
    if not 0 <= w < record.slots:
        raise ValueError(f"warmup must be in [0, {record.slots}), got {w}")
    return int(w)


def series(record: Any, warmup: int | None = None) -> dict[str, np.ndarray]:
    """Per-slot series after the warm-up cut.

    Returns
    -------
    dict with (T',) arrays:
        ``avg_age`` A-bar(t) = (1/D) sum_d A_d(t);
        ``avg_power_w`` P-bar(t) = (1/D) sum_d P_d(t) (silent devices count as 0);
        ``regret`` R(t); ``cum_regret`` R_c(t) = sum_{s<=t} R(s);
        ``cum_power_w`` sum_{s<=t} P-bar(s);
        ``reward`` r(t) of eq. (reward_function); ``cum_reward`` its running sum.
    """
    w0 = _cut(record, warmup)
    a = record.arrays
    d = record.n_devices
    avg_age = a["aoi_sum"][w0:] / d
    avg_power = a["power_sum_w"][w0:] / d
    regret = a["regret"][w0:].astype(float)
    zeta1, zeta2, unit = record.meta["reward"]
    p_unit = power_in_reward_unit(avg_power, unit, record.meta["power_ref_w"])
    # r(t) = -(1/D) sum_d (A_d + zeta1 P_d) - zeta2 R(t), eq. (reward_function) (zeta2 / D per device)
    reward = -(avg_age + zeta1 * p_unit) - regret_weight(zeta2, record.meta["regret_per_device"], d) * regret
    return {
        "avg_age": avg_age,
        "avg_power_w": avg_power,
        "regret": regret,
        "cum_regret": np.cumsum(regret),
        "cum_power_w": np.cumsum(avg_power),
        "reward": reward,
        "cum_reward": np.cumsum(reward),
    }


def summarize(record: Any, warmup: int | None = None) -> dict[str, float | int]:
    """The run's summary metrics (see :data:`SUMMARY_METRICS`).

    ``ergodic_age`` A_e = (1/T) sum_t A-bar(t) and ``ergodic_power_w``
    P_e = (1/T) sum_t P-bar(t) (Sec. VI-B); ``accumulative_regret``
    R_c(T) = sum_t R(t); ``mean_reward`` the accumulative reward r(T) of
    eq. (reward_function) (a time average); ``delivery_ratio`` deliveries per
    active device-slot; ``energy_j`` the UAVs' battery energy spent.
    """
    w0 = _cut(record, warmup)
    s = series(record, w0)
    a = record.arrays
    active = int(a["active_count"][w0:].sum())
    deliveries = int(a["deliveries"][w0:].sum())
    quantum_j = record.meta["battery_j"] / record.meta["battery_quanta"]
    mode = a["mode"][w0:]
    trips = int(trips_started(mode).sum())
    return {
        "ergodic_age": float(s["avg_age"].mean()),
        "ergodic_power_w": float(s["avg_power_w"].mean()),
        "accumulative_regret": int(s["regret"].sum()),
        "mean_reward": float(s["reward"].mean()),
        "deliveries": deliveries,
        "delivery_ratio": float(deliveries / active) if active else 0.0,
        "recharge_trips": trips,
        "energy_j": float(a["cost"][w0:].sum() * quantum_j),
    }
