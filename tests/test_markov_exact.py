"""The exact (S, phase, AoI) chains of analysis.markov_exact: two routes, the closed-form limits,
and the simulator held to them within confidence intervals over replications (as Ciw does).

Slowly switching events make the plain replication mean noisy (a run's AoI
follows how long its events happened to stay on), so the simulator tests use
a control variate: the run's time average of the model's E[mean AoI | event
path] (``ExactAoi.given_events``), a function of the recorded events alone.
Its expectation is the exact mean because the events' law is known (and
tested in test_theory); the simulator's activity draws, schedules,
deliveries and AoI bookkeeping stay outside it, and are what is tested. The
intervals are 99.9 % (Bonferroni-corrected over the quantities of a test);
a perturbed value (+-3 %) and the memoryless formula (which ignores the
events' memory) must fall outside them, so the tests can fail.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from analysis import simulate
from analysis.confidence import control_variate_interval, t_interval
from analysis.markov_exact import aoi_tail, device_aoi, exact_aoi, tdma_periods
from analysis.theory import (
    rw_mean_aoi_memoryless,
    tdma_mean_aoi_always_active,
    tdma_mean_aoi_memoryless,
)
from desim_uav.errors import DesimError
from desim_uav.metrics import summarize
from desim_uav.prediction.joint import JointChain
from desim_uav.scenario import preset
from desim_uav.world import build_world
from policies import make_policy
from policies.tdma import split_by_angle
from tests.conftest import always_active
from tests.test_theory import memoryless_scenario

LEVEL = 0.999


def small_model(seed: int = 0, k: int = 2):
    rng = np.random.default_rng(seed)
    chain = JointChain.from_params(rng.uniform(0.05, 0.4, k), rng.uniform(0.05, 0.4, k), rng.uniform(0, 1, (1, k)))
    return chain.dense_transition(), chain.init, chain.q[:, 0]


@pytest.mark.parametrize("service", [np.eye(3)[0], np.eye(4)[2], np.array([0.3]), np.array([1.0])])
def test_chain_and_survival_routes_agree(service):
    P, pi_s, q = small_model()
    a_max = 12
    res = device_aoi(P, pi_s, q, service, a_max)
    tail = aoi_tail(P, pi_s, q, service, a_max)
    dist = tail - np.append(tail[1:], 0.0)  # P(A = a) = P(A >= a) - P(A >= a + 1)
    np.testing.assert_allclose(res.distribution, dist, atol=1e-12)
    assert res.mean == pytest.approx(tail.sum(), abs=1e-10)
    assert res.p_cap == pytest.approx(tail[-1], abs=1e-12)
    assert res.delivery_rate == pytest.approx(service.mean() * (pi_s @ q))


def test_memoryless_limits_match_closed_forms():
    sc = memoryless_scenario()
    world = build_world(sc)
    q, u, a_max = world.stationary_activity, sc.uav.count, sc.aoi.a_max
    assert exact_aoi(sc, "random").mean == pytest.approx(rw_mean_aoi_memoryless(q, u, a_max), rel=1e-9)
    periods = tdma_periods(world)
    assert exact_aoi(sc, "tdma").mean == pytest.approx(tdma_mean_aoi_memoryless(q, periods, a_max), rel=1e-9)
    # the literal reset on scheduling: every device behaves as if always active
    lit = sc.override({"aoi.reset": "schedule"})
    assert exact_aoi(lit, "random").mean == pytest.approx(rw_mean_aoi_memoryless(np.ones_like(q), u, a_max), rel=1e-9)
    # ... and the closed form itself, uncapped, is (n (2 - q)/q + 1)/2
    assert tdma_mean_aoi_memoryless([0.4], [5], 10_000) == pytest.approx((5 * 1.6 / 0.4 + 1) / 2)


@pytest.mark.parametrize("d, u", [(10, 2), (10, 3)])
def test_always_active_tdma_is_the_staircase(d, u):
    sc = preset("paper").override({"devices.count": d, "uav.count": u, **always_active(d)})
    world = build_world(sc)
    shares = [len(s) for s in split_by_angle(world.device_xy, u)]
    res = exact_aoi(sc, "tdma")
    assert res.mean == pytest.approx(tdma_mean_aoi_always_active(shares), abs=1e-9)
    assert np.all(res.p_cap < 1e-12)


def test_unknown_policy_is_a_clear_error():
    with pytest.raises(DesimError, match="exact evaluation covers"):
        exact_aoi("paper", "greedy")


# -- the simulator against the chains ----------------------------------------------------------

R = 10


def replicate(scenario, policy: str, exact, rounds: int):
    """(ergodic ages, capped fractions, delivery ratios, the two controls) over R seeds.

    Warm-up A_max removes the initial bias exactly (module docstring of
    analysis.markov_exact); the measured span is a whole number of TDMA rounds.
    """
    world = build_world(scenario)
    warm = world.scenario.aoi.a_max
    period = math.lcm(*(int(n) for n in set(tdma_periods(world))))
    slots = warm + period * math.ceil(rounds / period)
    out = {k: [] for k in ("age", "cap", "ratio", "x_age", "x_cap", "dev_age", "x_dev_age")}
    for seed in range(R):
        rec = simulate(scenario, make_policy(policy), slots=slots, seed=seed, full=True)
        A = rec.arrays["A"][warm:]
        summ = summarize(rec, warmup=warm)
        out["age"].append(summ["ergodic_age"])
        out["ratio"].append(summ["delivery_ratio"])
        out["cap"].append(float((A == world.scenario.aoi.a_max).mean()))
        given = exact.given_events(rec.arrays["S"], warm)
        out["x_age"].append(float(given["age"].mean()))
        out["x_cap"].append(float(given["cap"].mean()))
        out["dev_age"].append(A.mean(axis=0))
        out["x_dev_age"].append(given["device_age"].mean(axis=0))
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize("name", ["paper", "paper-slow", "bursty"])
@pytest.mark.parametrize("policy", ["tdma", "random"])
def test_simulator_matches_exact_chain(name, policy):
    sc = preset(name)
    world = build_world(sc)
    exact = exact_aoi(sc, policy)
    runs = replicate(sc, policy, exact, rounds=6_000)
    level = 1 - (1 - LEVEL) / 3  # Bonferroni over mean AoI, P(A = A_max), delivery ratio
    age = control_variate_interval(runs["age"], runs["x_age"], exact.mean, level)
    assert age.contains(exact.mean), (age, exact.mean)
    cap = control_variate_interval(runs["cap"], runs["x_cap"], exact.p_cap.mean(), level)
    assert cap.contains(exact.p_cap.mean()), (cap, exact.p_cap.mean())
    ratio = t_interval(runs["ratio"], level)
    assert ratio.contains(exact.delivery_ratio), (ratio, exact.delivery_ratio)
    # every device on its own (Bonferroni over the D devices)
    d = world.n_devices
    for j in range(d):
        ci = control_variate_interval(runs["dev_age"][:, j], runs["x_dev_age"][:, j], exact.per_device[j], 1 - (1 - LEVEL) / d)
        assert ci.contains(exact.per_device[j]), (j, ci, exact.per_device[j])
    # without the control the plain interval agrees too, only wider
    plain = t_interval(runs["age"], level)
    assert plain.contains(exact.mean) and plain.half_width > age.half_width
    # teeth: 3 % off is rejected, and so is the memoryless formula, blind to the events' memory
    for wrong in (exact.mean * 1.03, exact.mean * 0.97):
        assert not age.contains(wrong), (age, wrong)
    q, a_max = world.stationary_activity, sc.aoi.a_max
    if policy == "random":
        blind = rw_mean_aoi_memoryless(q, world.n_uavs, a_max)
    else:
        blind = tdma_mean_aoi_memoryless(q, tdma_periods(world), a_max)
    assert not age.contains(blind), (age, blind)


def test_control_variate_interval_covers_at_its_level():
    """Synthetic (Y, X) with E[Y] = 2 known: the regression interval covers about `level` of the time."""
    rng = np.random.default_rng(5)
    trials, n, level = 2000, 10, 0.9
    hits = 0
    for _ in range(trials):
        x = rng.normal(1.0, 1.0, n)
        y = 2.0 + 3.0 * (x - 1.0) + rng.normal(0.0, 0.5, n)
        hits += control_variate_interval(y, x, 1.0, level).contains(2.0)
    se = math.sqrt(level * (1 - level) / trials)
    assert abs(hits / trials - level) < 4 * se, hits / trials
    with pytest.raises(ValueError):
        control_variate_interval([1.0, 2.0, 3.0], [1.0, 1.0, 1.0], 1.0)


@pytest.mark.parametrize("policy", ["tdma", "random"])
def test_control_has_the_exact_mean(policy):
    """sum over every event path of P(path) x given_events(path) is the chain's mean, exactly."""
    d, a_max = 2, 5
    sc = preset("paper").override({
        "devices.count": d, "uav.count": 1, "aoi.a_max": a_max, "events.count": 1,
        "events.eps_on": [0.3], "events.eps_off": [0.2], "events.activation": [[0.9], [0.6]],
    })
    exact = exact_aoi(sc, policy)
    start, T = a_max - 1, a_max - 1 + d  # one whole TDMA round of d slots after the window
    P = JointChain.from_params([0.3], [0.2], [[0.9], [0.6]]).dense_transition()
    pi = np.array([0.4, 0.6])
    age = cap = 0.0
    for bits in itertools.product((0, 1), repeat=T):
        prob = pi[bits[0]] * np.prod([P[a, b] for a, b in itertools.pairwise(bits)])
        g = exact.given_events(np.array(bits)[:, None], start)
        age += prob * g["age"].mean()
        cap += prob * g["cap"].mean()
    assert age == pytest.approx(exact.mean, abs=1e-12)
    assert cap == pytest.approx(exact.p_cap.mean(), abs=1e-12)
    with pytest.raises(ValueError, match="start must be"):
        exact.given_events(np.zeros((T, 1)), 0)


def test_serving_every_active_device_bounds_every_policy_slot_by_slot():
    """Same seed, same activity (CRN): no U = 2 policy's AoI is below the serve-all path at any slot,
    and the serve-all path is what genie with U = D delivers; its exact mean lies below every policy's."""
    from analysis.markov_exact import serve_all_bound

    sc = preset("paper")
    d = sc.devices.count
    everyone = sc.override({"uav.count": d})
    for seed in (3, 4):
        floor = simulate(everyone, make_policy("genie"), 1500, seed=seed, full=True).arrays
        assert floor["regret"].sum() == 0  # every active device served: none left waiting
        for name in ("random", "tdma", "greedy", "genie"):
            a = simulate(sc, make_policy(name), 1500, seed=seed, full=True).arrays
            assert np.all(a["aoi_sum"] >= floor["aoi_sum"]), (name, seed)
            assert a["aoi_sum"].sum() > floor["aoi_sum"].sum()  # U = 2 cannot keep up with every device
    bound = serve_all_bound(sc).mean
    assert bound < exact_aoi(sc, "tdma").mean < exact_aoi(sc, "random").mean
    assert bound > (d / sc.uav.count + 1) / 2  # tighter than the (D/U + 1)/2 bound here
    with pytest.raises(DesimError, match="aoi.reset"):
        serve_all_bound(sc.override({"aoi.reset": "schedule"}))
