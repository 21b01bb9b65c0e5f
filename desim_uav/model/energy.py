"""Rotary-wing propulsion energy and the quantised battery (Sec. II-A).

Energies are in battery quanta: one quantum is E / e_max joules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from desim_uav.model.channel import (
    channel_gain_uav_bs,
    db_to_linear,
    dbm_to_watts,
    relay_energy_quanta,
    snr_factor,
)
from desim_uav.model.grid import cell_to_xy, slot_duration_s, steps_to_nearest_depot


def rotor_power_w(
    v: float,
    p0: float,
    p1: float,
    v_tip: float,
    v0: float,
    d0: float,
    rho: float,
    solidity: float,
    disc_area: float,
) -> float:
    """Propulsion power of a rotary-wing UAV at speed ``v`` (W); e_u^F of Sec. II-A without e_max/E.

    P(v) = P0 (1 + 3 v^2 / v_tip^2)
         + P1 (sqrt(1 + v^4 / (4 v0^4)) - v^2 / (2 v0^2))^(1/2)
         + 1/2 d0 rho mu0 Z v^3.

    Hovering is ``v = 0``: P(0) = P0 + P1. The induced term is evaluated as
    1 / (sqrt(1 + x^2) + x) with x = v^2 / (2 v0^2), which equals
    sqrt(1 + x^2) - x but does not cancel catastrophically when v >> v0 (the
    paper's literal v0 = 0.002 m/s gives x ~ 8e7).
    """
    x = v * v / (2.0 * v0 * v0)
    induced = 1.0 / (math.sqrt(1.0 + x * x) + x)
    return p0 * (1.0 + 3.0 * v * v / (v_tip * v_tip)) + p1 * math.sqrt(induced) + 0.5 * d0 * rho * solidity * disc_area * v**3


def battery_step(e_u: int, e_t: float, e_f: float, serving: bool) -> int:
    """e_u(t+1) of eq. (available_energy): e_u - ceil(e_t + e_f) when serving, else e_u - ceil(e_f)."""
    return e_u - math.ceil(e_t + e_f) if serving else e_u - math.ceil(e_f)


def delta_u(battery: int, cell: tuple[int, int], cells: int, fly_cost: int) -> int:
    """Delta_u (Sec. V-A.1): available quanta minus the quanta needed to fly to the nearest depot."""
    return battery - steps_to_nearest_depot(cell, cells) * fly_cost


@dataclass(frozen=True)
class SlotCosts:
    """Integer battery quanta a UAV pays per slot, after the ceiling of eq. (available_energy).

    Attributes
    ----------
    fly, hover
        Quanta of a slot spent moving one grid step / hovering without serving.
    serve_fly, serve_hover
        (cells, cells) quanta of a slot that also relays a packet to the BS
        from that grid point: ceil(e_u^t + e_u^F).
    max_service
        The largest cost any single slot in service can have.
    relay_quanta
        (cells, cells) e_u^t before the ceiling, for inspection.
    """

    fly: int
    hover: int
    serve_fly: np.ndarray
    serve_hover: np.ndarray
    max_service: int
    relay_quanta: np.ndarray
    fly_power_w: float
    hover_power_w: float


def propulsion_powers(sc: Any) -> tuple[float, float]:
    """(P(v_u), P(0)) in watts for scenario ``sc``."""
    r = sc.rotor
    args = (
        r.blade_profile_power_w,
        r.induced_power_w,
        r.tip_speed_mps,
        r.induced_velocity_mps,
        r.fuselage_drag_ratio,
        r.air_density_kg_m3,
        r.rotor_solidity,
        r.rotor_disc_area_m2,
    )
    return rotor_power_w(sc.uav.speed_mps, *args), rotor_power_w(0.0, *args)


@dataclass(frozen=True)
class SlotEnergy:
    """Battery quanta of one slot before the ceiling of eq. (available_energy) (see :func:`slot_energy`).

    ``fly``, ``hover``: propulsion, e_u^F(v_u) and e_u^F(0); ``relay``: (cells, cells) e_u^t from each
    grid point; ``fly_power_w``, ``hover_power_w``: P(v_u), P(0) in watts.
    """

    fly: float
    hover: float
    relay: np.ndarray
    fly_power_w: float
    hover_power_w: float


def slot_energy(sc: Any) -> SlotEnergy:
    """Per-slot energies of scenario ``sc`` in quanta, as real numbers (:func:`slot_costs` rounds them up).

    With ``uav.slot_energy = "literal"`` a slot costs (e_max/E) x power, as
    eq. (e_u^F) is printed; with ``"tau"`` propulsion is charged for the whole
    slot, tau seconds. Relay energy is sigma^2/g x (2^(M/B)-1) x 1 s either way:
    at that power a packet of M bits takes exactly M / (B log2(1 + SNR)) = 1 s.
    """
    q_per_j = sc.uav.battery_quanta / sc.uav.battery_j
    p_fly, p_hover = propulsion_powers(sc)
    seconds = 1.0
    if sc.uav.slot_energy == "tau":
        seconds = slot_duration_s(sc.grid.spacing_m, sc.uav.speed_mps)
    n = sc.grid.cells
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    xy = cell_to_xy(np.stack([ii, jj], axis=-1), n, sc.grid.spacing_m)
    gain = channel_gain_uav_bs(xy, sc.uav.height_m, sc.bs.height_m, db_to_linear(sc.channel.g0_db))
    snr = snr_factor(sc.channel.packet_bits, sc.channel.bandwidth_hz)
    et = relay_energy_quanta(gain, dbm_to_watts(sc.channel.noise_dbm), snr, q_per_j)
    return SlotEnergy(q_per_j * p_fly * seconds, q_per_j * p_hover * seconds, et, p_fly, p_hover)


def slot_costs(sc: Any) -> SlotCosts:
    """Per-slot battery costs of scenario ``sc`` (see :class:`SlotCosts`): :func:`slot_energy` rounded up."""
    e = slot_energy(sc)
    serve_fly = np.ceil(e.relay + e.fly).astype(np.int64)
    serve_hover = np.ceil(e.relay + e.hover).astype(np.int64)
    return SlotCosts(
        fly=math.ceil(e.fly),
        hover=math.ceil(e.hover),
        serve_fly=serve_fly,
        serve_hover=serve_hover,
        max_service=int(max(serve_fly.max(), serve_hover.max())),
        relay_quanta=e.relay,
        fly_power_w=e.fly_power_w,
        hover_power_w=e.hover_power_w,
    )
