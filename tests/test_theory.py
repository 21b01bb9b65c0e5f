"""The simulator held to closed forms within confidence intervals over replications (as Ciw does).

The seeds are fixed, so each test is deterministic; the intervals are wide
enough (99.9 %, Bonferroni-corrected where several quantities are tested) that
a correct simulator fails them with negligible probability on any seeds,
while a modelling error of a few percent does not pass.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis import simulate
from analysis.confidence import t_interval
from analysis.theory import (
    aoi_lower_bound,
    charge_cycle_slots,
    device_activity_probability,
    event_on_probability,
    hover_power_quanta,
    rw_mean_aoi_memoryless,
    service_slots_per_charge,
    tdma_mean_aoi_always_active,
    tdma_mean_aoi_memoryless,
)
from desim_uav.metrics import summarize
from desim_uav.model.energy import slot_costs
from desim_uav.scenario import preset
from desim_uav.world import build_world
from policies import make_policy
from policies.base import Policy
from policies.tdma import split_by_angle
from tests.conftest import always_active

LEVEL = 0.999


@pytest.mark.parametrize("d, u", [(10, 2), (12, 3), (10, 3), (9, 1)])
def test_tdma_always_active_staircase(d, u):
    sc = preset("paper").override({"devices.count": d, "uav.count": u, **always_active(d)})
    shares = [len(s) for s in split_by_angle(build_world(sc).device_xy, u)]
    expect = tdma_mean_aoi_always_active(shares)
    if d % u == 0:
        assert expect == pytest.approx((d / u + 1) / 2)
        assert expect == pytest.approx(aoi_lower_bound(d, u))
    warm = max(shares)
    values = [
        summarize(simulate(sc, make_policy("tdma"), slots=600, seed=s), warmup=warm)["ergodic_age"]
        for s in range(5)
    ]
    ci = t_interval(values, LEVEL)
    # the staircase is deterministic, recharging trips included (direct-to-BS fallback)
    assert abs(ci.mean - expect) <= ci.half_width + 1e-9, (ci, expect)
    assert ci.half_width < 1e-9


def memoryless_scenario():
    # eps_on + eps_off = 1 for every event: S(t), hence W(t), is i.i.d. over slots.
    return preset("memoryless").override(
        {
            "events.activation": [[0.9, 0.1, 0.0], [0.3, 0.3, 0.3], [0.0, 0.0, 0.5], [0.2, 0.8, 0.1],
                                  [0.6, 0.0, 0.0], [0.1, 0.1, 0.9], [0.0, 0.7, 0.0], [0.4, 0.4, 0.4],
                                  [0.05, 0.05, 0.2], [1.0, 0.0, 0.0]],
        }
    )


def test_random_walk_memoryless_closed_form():
    sc = memoryless_scenario()
    world = build_world(sc)
    q = world.stationary_activity
    expect = rw_mean_aoi_memoryless(q, sc.uav.count, sc.aoi.a_max)
    values = [
        summarize(simulate(sc, make_policy("random"), slots=12000, seed=s), warmup=200)["ergodic_age"]
        for s in range(8)
    ]
    ci = t_interval(values, LEVEL)
    assert ci.contains(expect), (ci, expect)
    # and the test has teeth: a 3 % error in the delivery rate would fall outside the interval
    wrong = rw_mean_aoi_memoryless(q * 1.03, sc.uav.count, sc.aoi.a_max)
    assert not ci.contains(wrong), (ci, wrong)


def test_tdma_memoryless_closed_form():
    sc = memoryless_scenario()
    world = build_world(sc)
    q = world.stationary_activity
    periods = np.zeros(world.n_devices, dtype=np.int64)
    for share in split_by_angle(world.device_xy, sc.uav.count):
        periods[share] = len(share)
    expect = tdma_mean_aoi_memoryless(q, periods, sc.aoi.a_max)
    # warm-up A_max removes the start exactly; the measured span is a whole number of rounds
    values = [
        summarize(simulate(sc, make_policy("tdma"), slots=12050, seed=s), warmup=50)["ergodic_age"]
        for s in range(8)
    ]
    ci = t_interval(values, LEVEL)
    assert ci.contains(expect), (ci, expect)
    # teeth at 5 %: TDMA's replications spread more than RW's (its rarely active devices sit at
    # A_max for long stretches); the 3 % teeth on TDMA are in test_markov_exact, with a control
    # variate, and the exact chain equals this closed form to 1e-9 there
    for wrong in (expect * 1.05, expect * 0.95):
        assert not ci.contains(wrong), (ci, wrong)


@pytest.mark.parametrize("name, d, u", [("paper", 10, 2), ("paper", 12, 3), ("dense", 100, 8), ("bursty", 10, 3)])
@pytest.mark.parametrize("policy", ["greedy", "genie", "tdma", "random"])
def test_no_policy_beats_the_aoi_lower_bound(name, d, u, policy):
    """In every slot, at most U ages are 1, at most U are 2, ... so the mean AoI is >= (D/U + 1)/2.

    Checked slot by slot, not just on average: a slot's ages sorted are at
    least ceil(i/U) for the i-th device once every device could have been
    served (t >= ceil(D/U)), whatever the policy (recharging UAVs included,
    through the direct-to-BS fallback). Needs A_max >= D/U.
    """
    sc = preset(name).override({"devices.count": d, "uav.count": u})
    assert sc.aoi.a_max >= d / u
    rec = simulate(sc, make_policy(policy), slots=1500, seed=3)
    avg = rec.arrays["aoi_sum"][math.ceil(d / u):] / d
    bound = aoi_lower_bound(d, u)
    assert avg.min() >= bound - 1e-12, (policy, avg.min(), bound)
    # the slot-wise pigeonhole floor, sum_i ceil(i/U) / D, is the sharper form when U does not divide D
    floor = sum(math.ceil(i / u) for i in range(1, d + 1)) / d
    assert floor >= bound and avg.min() >= floor - 1e-12


def test_long_run_activity_and_event_frequencies():
    sc = preset("paper")  # Markov (not memoryless) traffic: the marginals still have closed forms
    world = build_world(sc)
    p_dev = device_activity_probability(world.eps_on, world.eps_off, world.activation)
    p_evt = event_on_probability(world.eps_on, world.eps_off)
    recs = [simulate(sc, make_policy("random"), slots=8000, seed=s, full=True) for s in range(10)]
    d, k = world.n_devices, world.n_events
    level = 1 - (1 - LEVEL) / (d + k)  # Bonferroni over the D + K quantities
    for j in range(d):
        ci = t_interval([r.arrays["W"][:, j].mean() for r in recs], level)
        assert ci.contains(p_dev[j]), (j, ci, p_dev[j])
    for j in range(k):
        ci = t_interval([r.arrays["S"][:, j].mean() for r in recs], level)
        assert ci.contains(p_evt[j]), (j, ci, p_evt[j])


class HoverAt(Policy):
    """Stays where it took off; schedules device 0 (or nobody)."""

    name = "hover"

    def __init__(self, serve: bool):
        super().__init__()
        self.serve = serve

    def _predict(self, obs, deterministic):
        a = np.zeros((len(obs.uav_cell), 2), dtype=np.int64)
        a[:, 0] = 0 if self.serve else -1
        return a


def run_lengths(x: np.ndarray, value: int) -> list[int]:
    out, n = [], 0
    for v in x:
        if v == value:
            n += 1
        elif n:
            out.append(n)
            n = 0
    return out


@pytest.mark.parametrize("name, serve", [("paper", False), ("paper", True), ("physical", False)])
def test_slots_per_charge_match_energy_formulas(name, serve):
    sc = preset(name).override({"uav.count": 1, **always_active(10)})
    costs = slot_costs(sc)
    # hovering is v = 0 in e_u^F: by hand ceil(0.02 * 219.82) = 5 (paper), ceil(879.28 / 250) = 4 (physical)
    seconds = 4.0 if sc.uav.slot_energy == "tau" else 1.0
    hover = hover_power_quanta(sc.uav.battery_j, sc.uav.battery_quanta, 99.66, 120.16, seconds)
    assert hover == {"paper": 5, "physical": 4}[name] == costs.hover
    per_slot = int(costs.serve_hover[0, 0]) if serve else costs.hover
    n = service_slots_per_charge(sc.uav.battery_quanta, per_slot, costs.max_service, costs.fly, 0)
    cycle = charge_cycle_slots(n, 0, sc.charging.duration_slots)
    rec = simulate(sc, HoverAt(serve), slots=cycle * 4 + 3, seed=0)
    mode = rec.arrays["mode"][:, 0]
    assert run_lengths(mode, 0)[:4] == [n] * 4
    assert run_lengths(np.where(mode > 0, 1, 0), 1)[:4] == [sc.charging.duration_slots] * 4
    # four trips begin in these slots; recalled at the depot, each goes straight to charging
    assert rec.meta["trips_started"] == [4] and summarize(rec)["recharge_trips"] == 4
    # the battery goes down by exactly per_slot each slot of service
    b = rec.arrays["battery"][:n, 0]
    np.testing.assert_array_equal(b, sc.uav.battery_quanta - per_slot * np.arange(1, n + 1))
