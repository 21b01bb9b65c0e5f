"""The paper's system model as small pure functions, each citing its equation.

==========================  ===========================================  =====================
paper                       function                                     module
==========================  ===========================================  =====================
tau = L_g / v_u             :func:`slot_duration_s`                      ``grid``
eq. (directions)            :data:`MOVES`, :func:`apply_move`            ``grid``
eq. (3) g_{u,BS}            :func:`channel_gain_uav_bs`                  ``channel``
e_u^t                       :func:`relay_energy_quanta`                  ``channel``
P_d                         :func:`device_tx_power_w`                    ``channel``
e_u^F (hover: v = 0)        :func:`rotor_power_w`                        ``energy``
eq. (available_energy)      :func:`battery_step`, :func:`slot_costs`     ``energy``
Delta_u                     :func:`delta_u`                              ``energy``
eq. (activation_Prop)       :func:`activation_probability`               ``traffic``
stationary pi_k             :func:`stationary_on`                        ``traffic``
eq. (AoI_update)            :func:`aoi_update`                           ``aoi``
R(t) = min(omega, eta)      :func:`regret`                               ``aoi``
R(t) per wasted resource    :func:`regret_shares`                        ``reward``
eq. (reward_function)       :func:`immediate_reward`                     ``reward``
zeta2 (per device)          :func:`regret_weight`                        ``reward``
==========================  ===========================================  =====================
"""

from __future__ import annotations

from desim_uav.model.aoi import aoi_update, regret
from desim_uav.model.channel import (
    channel_gain_uav_bs,
    db_to_linear,
    dbm_to_watts,
    device_tx_power_w,
    relay_energy_quanta,
)
from desim_uav.model.energy import SlotCosts, battery_step, delta_u, rotor_power_w, slot_costs
from desim_uav.model.grid import MOVES, apply_move, slot_duration_s
from desim_uav.model.reward import immediate_reward, regret_shares, regret_weight
from desim_uav.model.traffic import activation_probability, stationary_activity, stationary_on

__all__ = [
    "MOVES",
    "SlotCosts",
    "activation_probability",
    "aoi_update",
    "apply_move",
    "battery_step",
    "channel_gain_uav_bs",
    "db_to_linear",
    "dbm_to_watts",
    "delta_u",
    "device_tx_power_w",
    "immediate_reward",
    "regret_shares",
    "regret_weight",
    "regret",
    "relay_energy_quanta",
    "rotor_power_w",
    "slot_costs",
    "slot_duration_s",
    "stationary_activity",
    "stationary_on",
]
