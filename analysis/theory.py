"""Closed-form baselines the simulator is held to (tests compare within confidence intervals).

Each function states its formula and the assumptions under which it is exact.
"""

from __future__ import annotations

import math

import numpy as np

from desim_uav.model.traffic import stationary_activity, stationary_on


def event_on_probability(eps_on, eps_off) -> np.ndarray:
    """Stationary P(S_k = 1) = eps_k^1 / (eps_k^0 + eps_k^1).

    Exact for each two-state chain of eq. (State_Matrix) with eps_k^0 + eps_k^1 > 0.
    """
    return stationary_on(eps_on, eps_off)


def device_activity_probability(eps_on, eps_off, p) -> np.ndarray:
    """Long-run P(w_d = 1) = 1 - prod_k (1 - pi_k p_dk).

    Exact because the K chains are independent and each on-event activates
    device d independently with p_dk (eq. (activation_Prop)).
    """
    return stationary_activity(eps_on, eps_off, p)


def tdma_mean_aoi_always_active(share_sizes) -> float:
    """Mean AoI of round-robin TDMA when every device is always active.

    A UAV owning n devices serves each once every n slots, so after each slot
    its devices' ages are 1, 2, ..., n: mean (n + 1) / 2. Over all devices,
    sum_u n_u (n_u + 1) / 2 / D, which is (D/U + 1) / 2 when U divides D.
    Assumes A_max >= n_u and AoI reset on delivery or on scheduling (the same
    here). Holds through recharging trips, because an away UAV's slot falls
    back to the direct-to-BS uplink and the round robin goes on.
    """
    n = np.asarray(share_sizes, dtype=float)
    return float(np.sum(n * (n + 1) / 2) / n.sum())


def aoi_lower_bound(n_devices: int, n_uavs: int) -> float:
    """(D/U + 1) / 2: no policy serving U devices per slot has a lower mean AoI.

    Each slot at most U ages reset to 1; the best a schedule can do is
    the TDMA staircase 1..D/U. Exact when U divides D; a lower bound otherwise.
    """
    return (n_devices / n_uavs + 1) / 2


def rw_mean_aoi_memoryless(q, n_uavs: int, a_max: int) -> float:
    """Mean AoI of random walk scheduling under memoryless traffic.

    With eps_on + eps_off = 1 every event, hence every device, is i.i.d. over
    slots; RW schedules each device with probability U / D independently of
    the traffic, so device d is delivered with s_d = (U/D) q_d per slot and
    its age is a capped geometric chain with mean
    sum_{k=0}^{A_max - 1} (1 - s_d)^k = (1 - (1 - s_d)^{A_max}) / s_d.
    The network mean averages this over d. Assumes U <= D and AoI reset on
    delivery.
    """
    q = np.asarray(q, dtype=float)
    d = q.size
    s = min(n_uavs, d) / d * q
    with np.errstate(divide="ignore", invalid="ignore"):
        m = np.where(s > 0, (1 - (1 - s) ** a_max) / np.where(s > 0, s, 1), float(a_max))
    return float(m.mean())


def tdma_mean_aoi_memoryless(q, period, a_max: int) -> float:
    """Mean AoI of round-robin TDMA under memoryless traffic.

    With eps_on + eps_off = 1 device d is active i.i.d. over slots with
    q_d; TDMA schedules it once every n_d = ``period[d]`` slots, so each
    service delivers with probability q_d independently. In a slot phi
    slots after one of its service slots (phi = 0..n_d - 1, each a fraction
    1/n_d of the time) the last delivery was g whole rounds before, with
    P(g) = q_d (1 - q_d)^g, so A_d = min(phi + 1 + n_d g, A_max) and

        E[A_d] = (1/n_d) sum_phi sum_{g >= 0} q_d (1 - q_d)^g min(phi + 1 + n_d g, A_max),

    (q_d = 0 gives A_max; q_d = 1 gives the staircase (n_d + 1)/2 of
    :func:`tdma_mean_aoi_always_active`). Uncapped this is
    (n_d (2 - q_d)/q_d + 1) / 2. The network mean averages over d. Assumes
    AoI reset on delivery; recharging trips do not matter (direct-to-BS fallback).
    """
    q = np.asarray(q, dtype=float).ravel()
    n = np.broadcast_to(np.asarray(period, dtype=np.int64), q.shape)
    g = np.arange(a_max)  # g = a_max rounds is past the cap for any n >= 1
    out = np.empty(q.size)
    for d, (qd, nd) in enumerate(zip(q.tolist(), n.tolist(), strict=True)):
        phi = np.arange(nd)[:, None]
        weights = qd * (1.0 - qd) ** g
        body = (weights * np.minimum(phi + 1 + nd * g, a_max)).sum(axis=1)
        out[d] = float((body + a_max * (1.0 - qd) ** a_max).mean())
    return float(out.mean())


def service_slots_per_charge(
    battery: int, slot_cost: int, max_service_cost: int, fly_cost: int, steps_home: int
) -> int:
    """Slots of service on one charge for a UAV that stays ``steps_home`` steps from its depot.

    The recall rule (docs/MODEL.md) ends service before the slot k at which
    e_u - k c - c_max - (s + 1) c_fly < 0, so the UAV serves
    floor((e_u - c_max - (s + 1) c_fly) / c) + 1 slots, each costing c quanta
    (eq. (available_energy): c = ceil(e^t + e^F) or ceil(e^F)).
    """
    margin = battery - max_service_cost - (steps_home + 1) * fly_cost
    if margin < 0:
        return 0
    return margin // slot_cost + 1


def charge_cycle_slots(service_slots: int, steps_home: int, charge_slots: int) -> int:
    """Slots from one take-off to the next: service, the flight home, charging.

    At least one slot is spent away even when the UAV is recalled at its
    depot with a zero charging time.
    """
    return service_slots + max(steps_home + charge_slots, 1)


def endurance_s(service_slots: int, tau_s: float) -> float:
    """Seconds of service per charge, service_slots * tau."""
    return service_slots * tau_s


def hover_power_quanta(battery_j: float, battery_quanta: int, p0: float, p1: float, seconds: float = 1.0) -> int:
    """ceil((e_max / E) (P0 + P1) x seconds): hovering is v = 0 in e_u^F."""
    return math.ceil(battery_quanta / battery_j * (p0 + p1) * seconds)
