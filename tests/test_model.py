"""The pure model against numbers worked out by hand from Table I."""

from __future__ import annotations

import math

import numpy as np
import pytest

from desim_uav.model import (
    activation_probability,
    aoi_update,
    battery_step,
    channel_gain_uav_bs,
    db_to_linear,
    dbm_to_watts,
    delta_u,
    device_tx_power_w,
    immediate_reward,
    regret,
    regret_shares,
    regret_weight,
    relay_energy_quanta,
    rotor_power_w,
    slot_costs,
    slot_duration_s,
    stationary_activity,
    stationary_on,
)
from desim_uav.model.channel import snr_factor
from desim_uav.model.grid import apply_move, path_to_nearest_depot, steps_to_nearest_depot
from desim_uav.scenario import preset

# Table I: g0 = 30 dB -> 1000; sigma^2 = -100 dBm -> 1e-13 W; M/B = 5 -> 2^5 - 1 = 31
G0, NOISE, SNR = 1000.0, 1e-13, 31.0
PAPER_ROTOR = (99.66, 120.16, 120.0, 0.002, 0.48, 1.225, 0.0001, 0.5)


def test_units():
    assert db_to_linear(30) == pytest.approx(1000.0)
    assert dbm_to_watts(-100) == pytest.approx(1e-13)
    assert snr_factor(5e6, 1e6) == pytest.approx(31.0)


def test_tau():
    # tau = L_g / v_u = 100 m / 25 m/s
    assert slot_duration_s(100.0, 25.0) == 4.0


def test_channel_gain_at_bs_and_corner():
    # directly above the BS: g = 1000 / (100 - 15)^2 = 1000 / 7225
    assert channel_gain_uav_bs([0.0, 0.0], 100.0, 15.0, G0) == pytest.approx(1000 / 7225)
    # at the corner (500, 500): 1000 / (7225 + 500000)
    assert channel_gain_uav_bs([500.0, 500.0], 100.0, 15.0, G0) == pytest.approx(1000 / 507225)


def test_relay_energy():
    # e_u^t = (200/10000) * 1e-13 / g * 31, with 1/g = 7225/1000 above the BS
    g = 1000 / 7225
    assert relay_energy_quanta(g, NOISE, SNR, 0.02) == pytest.approx(0.02 * 1e-13 * 7.225 * 31)


def test_device_power():
    # P_d = 31 * 1e-13 / 1000 * (L^2 + h^2): 3.1e-15 * (0 + 100^2) = 3.1e-11 W right below the UAV
    assert device_tx_power_w(0.0, 100.0, NOISE, G0, SNR) == pytest.approx(3.1e-11)
    # 300 m away horizontally: 3.1e-15 * (90000 + 10000) = 3.1e-10 W
    assert device_tx_power_w(300.0**2, 100.0, NOISE, G0, SNR) == pytest.approx(3.1e-10)
    # direct to the BS, 500 m away, h_BS = 15 m: 3.1e-15 * (250000 + 225)
    assert device_tx_power_w(500.0**2, 15.0, NOISE, G0, SNR) == pytest.approx(3.1e-15 * 250225)


def test_rotor_power_hover_is_p0_plus_p1():
    assert rotor_power_w(0.0, *PAPER_ROTOR) == pytest.approx(99.66 + 120.16)


def test_rotor_power_literal_table_i_at_25mps():
    # P0 (1 + 3*625/14400) = 112.6400417; parasite 0.5*0.48*1.225*1e-4*0.5*15625 = 0.2296875;
    # induced: x = 625/(2*4e-6) = 7.8125e7, sqrt(1+x^2)-x = 1/(2x) = 6.4e-9, sqrt -> 8e-5, *120.16
    expect = 99.66 * (1 + 3 * 625 / 14400) + 120.16 * math.sqrt(6.4e-9) + 0.2296875
    assert rotor_power_w(25.0, *PAPER_ROTOR) == pytest.approx(expect, rel=1e-9)


def test_rotor_power_is_stable_where_naive_formula_cancels():
    v, v0 = 25.0, 0.002
    naive = math.sqrt(1 + v**4 / (4 * v0**4)) - v**2 / (2 * v0**2)
    assert naive <= 0 or abs(naive - 6.4e-9) / 6.4e-9 > 1e-3  # the textbook form loses the digits
    assert rotor_power_w(v, *PAPER_ROTOR) > 112.64  # ours keeps the induced term positive


def test_rotor_power_physical_constants():
    # v0 = 4.03, solidity 0.05, disc 0.503: x = 625 / (2 * 16.2409) = 19.2415
    x = 625 / (2 * 4.03**2)
    induced = 120.16 * math.sqrt(math.sqrt(1 + x * x) - x)
    parasite = 0.5 * 0.48 * 1.225 * 0.05 * 0.503 * 25**3
    expect = 99.66 * (1 + 3 * 625 / 14400) + induced + parasite
    got = rotor_power_w(25.0, 99.66, 120.16, 120.0, 4.03, 0.48, 1.225, 0.05, 0.503)
    assert got == pytest.approx(expect, rel=1e-9)
    assert got == pytest.approx(247.53, abs=0.01)


def test_slot_costs_paper_and_physical():
    c = slot_costs(preset("paper"))
    # flying: ceil(0.02 * 112.876) = ceil(2.2575) = 3; hovering: ceil(0.02 * 219.82) = ceil(4.3964) = 5
    assert (c.fly, c.hover, c.max_service) == (3, 5, 5)
    assert c.relay_quanta.max() < 1e-9  # e_u^t is negligible next to e_u^F in Table I's units
    p = slot_costs(preset("physical"))
    # tau = 4 s, 250 J per quantum: ceil(247.53 * 4 / 250) = ceil(3.96) = 4; ceil(879.28 / 250) = 4
    assert (p.fly, p.hover) == (4, 4)


def test_battery_step_eq_available_energy():
    assert battery_step(200, 0.1, 2.2575, serving=True) == 200 - 3
    assert battery_step(200, 0.9, 2.2575, serving=True) == 200 - 4  # ceil of the sum, not each
    assert battery_step(200, 0.9, 2.2575, serving=False) == 200 - 3


def test_delta_and_depot_geometry():
    assert steps_to_nearest_depot((5, 5), 11) == 10
    assert steps_to_nearest_depot((1, 9), 11) == 2
    assert delta_u(100, (5, 5), 11, 3) == 100 - 30
    assert path_to_nearest_depot((2, 1), 11) == [(1, 1), (0, 1), (0, 0)]
    assert path_to_nearest_depot((0, 0), 11) == []


def test_moves():
    assert apply_move((0, 0), 1, 11) == ((0, 1), True)  # north is +y
    assert apply_move((0, 0), 4, 11) == ((0, 0), False)  # west leaves the grid
    assert apply_move((3, 3), 3, 11) == ((4, 3), True)


def test_activation_probability():
    p = np.array([[0.5, 0.2], [0.0, 1.0]])
    # both on: 1 - 0.5*0.8 = 0.6 ; 1 - 1*0 = 1
    np.testing.assert_allclose(activation_probability([1, 1], p), [0.6, 1.0])
    np.testing.assert_allclose(activation_probability([0, 0], p), [0.0, 0.0])
    np.testing.assert_allclose(activation_probability([[1, 0], [0, 1]], p), [[0.5, 0.0], [0.2, 1.0]])


def test_stationary():
    np.testing.assert_allclose(stationary_on([0.1, 0.2], [0.3, 0.2]), [0.25, 0.5])
    p = np.array([[0.4, 1.0]])
    # 1 - (1 - 0.25*0.4)(1 - 0.5*1) = 1 - 0.9*0.5 = 0.55
    np.testing.assert_allclose(stationary_activity([0.1, 0.2], [0.3, 0.2], p), [0.55])


def test_aoi_update():
    np.testing.assert_array_equal(aoi_update([1, 4, 50], [False, True, False], 50), [2, 1, 50])


def test_regret():
    # the paper's example: d1 active, d2 silent, alpha = [0, 1] -> regret 1
    assert regret([False, True], [True, False]) == 1
    assert regret([True, False], [True, False]) == 0
    # two wasted resources but only one active device missed: min(2, 1)
    assert regret([False, True, True], [True, False, False]) == 1


def test_regret_counts_idle_resources():
    # two UAVs, one idle, one serving active d1, while d2 is active too: the idle UAV is a wasted
    # resource (omega = 2 - 1 = 1), d2 is missed (eta = 1) -> 1; without idle counting, 0
    assert regret([True, False, False], [True, True, False], resources=2) == 1
    assert regret([True, False, False], [True, True, False]) == 0
    # idle while nobody is active: no device missed, no regret
    assert regret([False, False], [False, False], resources=2) == 0
    # both serve silent devices while one is active: min(2, 1) either way
    assert regret([False, True, True], [True, False, False], resources=2) == 1


def test_regret_shares_split_regret_over_the_wasted_resources():
    # three UAVs: d0 delivered, d1 and d2 scheduled silent (resources 3): omega = 2, and with
    # one active device missed R = min(2, 1) = 1, so each wasted resource carries 1/2
    assert regret_shares(1, [0, 1, 2], [0], 3) == ([1, 2], 0.5, 0.0)
    # two UAVs, one idle, the other on silent d4, two active devices missed: R = min(2, 2) = 2, the
    # silent device carries 1 and the idle resource 1
    assert regret_shares(2, [4], [], 2) == ([4], 1.0, 1.0)
    # both idle: all of R(t) is the idle resources'
    assert regret_shares(1, [], [], 2) == ([], 0.5, 1.0)
    # without idle counting (resources = the scheduled devices) only silent devices carry it
    assert regret_shares(1, [3, 5], [5], 2) == ([3], 1.0, 0.0)
    assert regret_shares(0, [3], [], 2) == ([], 0.0, 0.0)
    # the shares add up to R(t)
    silent, share, idle = regret_shares(2, [1, 2, 6], [6], 4)
    assert len(silent) * share + idle == pytest.approx(2)


def test_reward():
    # r = -(A + zeta1 P) - zeta2 R = -(5 + 25 * 0.1) - 500 * 1
    assert immediate_reward(5.0, 0.1, 1, 25.0, 500.0) == pytest.approx(-507.5)
    # with R(t) per device (reward.regret_per_device, D = 10): -(5 + 2.5) - 50 * 1
    assert immediate_reward(5.0, 0.1, 1, 25.0, regret_weight(500.0, True, 10)) == pytest.approx(-57.5)
    assert regret_weight(500.0, False, 10) == 500.0
