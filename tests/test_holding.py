"""Holding-time laws of the hidden events (``events.holding``): exact periods, moments, stationary start.

Statistical checks use 99.9 % intervals (Bonferroni-corrected where several
quantities are tested) on fixed seeds, as in tests/test_theory.py.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import simpy
from scipy import stats

from analysis import simulate
from analysis.confidence import t_interval
from analysis.theory import device_activity_probability, event_on_probability
from desim_cli.main import main
from desim_uav.errors import DesimError
from desim_uav.model.holding import (
    draw_holding,
    draw_residual,
    lognormal_params,
    residual_pmf,
    whole_period,
)
from desim_uav.model.traffic import activation_probability, stationary_on
from desim_uav.prediction.synthetic import sample_activity
from desim_uav.processes.event_chain import EventChain
from desim_uav.scenario import preset
from desim_uav.streams import stream
from policies import make_policy
from tests.test_scenario import errors_of

LEVEL = 0.999
Z = stats.norm.ppf(1 - (1 - LEVEL) / 2)


def runs(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(values, lengths) of the maximal constant runs of a 1-D array."""
    x = np.asarray(x)
    cut = np.flatnonzero(np.diff(x)) + 1
    starts = np.r_[0, cut]
    return x[starts], np.diff(np.r_[starts, x.size])


def toggle_log(eps_on, eps_off, seed, until, **law):
    env = simpy.Environment()
    times = []
    ch = EventChain(env, 0, eps_on, eps_off, np.random.default_rng(seed), lambda k, s: times.append(env.now), **law)
    s0 = ch.state
    env.run(until=until)
    return s0, np.array(times, dtype=np.int64)


# -- the law functions -----------------------------------------------------------------------
def test_whole_period_and_lognormal_parameters():
    assert (whole_period(0.0625), whole_period(0.04), whole_period(1.0)) == (16, 25, 1)
    assert whole_period(0.06) is None and whole_period(0.0) is None and whole_period(0.3) is None
    for m, cv in [(16.0, 0.5), (2.5, 1.3)]:
        mu, s = lognormal_params(m, cv)
        mean_y, var_y = np.exp(mu + s * s / 2), (np.exp(s * s) - 1) * np.exp(2 * mu + s * s)
        assert mean_y == pytest.approx(m - 1) and np.sqrt(var_y) == pytest.approx(cv * m)
    assert draw_holding("lognormal", 1.0, 0.5, np.random.default_rng(0), 50).tolist() == [1] * 50
    assert draw_holding("deterministic", 16.0, 0.5, None, 3).tolist() == [16] * 3


@pytest.mark.parametrize("m, cv", [(16.0, 0.5), (25.0, 1.0), (2.5, 0.5)])
def test_lognormal_mean_and_cv(m, cv):
    """E[H] = m exactly; cv <= CV(H) <= sqrt(cv^2 + 1/(4 m^2)) (the rounding adds < 1/4 to Var)."""
    batches = draw_holding("lognormal", m, cv, np.random.default_rng(7), 400_000).reshape(40, -1)
    assert batches.min() >= 1
    level = 1 - (1 - LEVEL) / 2  # mean and CV
    mean = t_interval(batches.mean(axis=1).tolist(), level)
    assert mean.contains(m), (mean, m)
    cvs = t_interval((batches.std(axis=1) / batches.mean(axis=1)).tolist(), level)
    hi = np.sqrt(cv**2 + 1 / (4 * m * m))
    assert cvs.mean + cvs.half_width >= cv and cvs.mean - cvs.half_width <= hi, (cvs, cv, hi)
    assert cvs.half_width < 0.05 * cv  # and the check is sharp enough to mean something


def test_lognormal_periods_of_an_event_chain():
    """The periods an EventChain lives (after its first, residual one) have means 1/eps_off and 1/eps_on."""
    eps_on, eps_off, cv = 0.1, 0.2, 0.8
    s0, t = toggle_log(eps_on, eps_off, 3, 150_000, holding="lognormal", holding_cv=cv)
    gaps = np.diff(t)  # gaps[i] is the period that began at toggle i
    on_first = not s0  # the state entered at the first toggle
    on = gaps[0::2] if on_first else gaps[1::2]
    off = gaps[1::2] if on_first else gaps[0::2]
    z = stats.norm.ppf(1 - (1 - LEVEL) / 8)  # two quantities of two periods
    for h, m in [(on, 1 / eps_off), (off, 1 / eps_on)]:
        half = z * h.std(ddof=1) / np.sqrt(h.size)
        assert abs(h.mean() - m) <= half, (h.mean(), m, half, h.size)
        # CV(H) lies in [cv, sqrt(cv^2 + 1/(4 m^2))] (test_lognormal_mean_and_cv); the sample CV's standard
        # error from 20 batches of the periods (about 0.017 here)
        b = h[: h.size // 20 * 20].reshape(20, -1)
        se = (b.std(axis=1) / b.mean(axis=1)).std(ddof=1) / np.sqrt(20)
        got = h.std() / h.mean()
        assert cv - z * se <= got <= np.sqrt(cv**2 + 1 / (4 * m * m)) + z * se, (got, cv, se)


# -- deterministic periods ---------------------------------------------------------------------
def test_deterministic_event_chain_runs_exactly():
    n_off, n_on = 25, 16
    firsts = {True: [], False: []}
    for seed in range(200):
        s0, t = toggle_log(0.04, 0.0625, seed, 1000, holding="deterministic")
        here, there = (n_on, n_off) if s0 else (n_off, n_on)
        assert 1 <= t[0] <= here
        gaps = np.diff(t)
        assert gaps[0::2].tolist() == [there] * len(gaps[0::2])
        assert gaps[1::2].tolist() == [here] * len(gaps[1::2])
        firsts[s0].append(int(t[0]))
    # the first period is the residual, uniform on 1..n (not n: the chain is stationary at slot 0)
    for s0, n in [(True, n_on), (False, n_off)]:
        counts = np.bincount(firsts[s0], minlength=n + 1)[1:]
        assert counts.size == n
        chi2 = ((counts - counts.sum() / n) ** 2 / (counts.sum() / n)).sum()
        assert chi2 < stats.chi2.ppf(1 - (1 - LEVEL) / 2, n - 1), (s0, counts)


def test_deterministic_runs_in_a_simulated_trace():
    sc = preset("paper").override({"events.holding": "deterministic"})
    rec = simulate(sc, make_policy("random"), slots=1500, seed=2, full=True)
    S = rec.arrays["S"]
    for k in range(S.shape[1]):
        vals, lens = runs(S[:, k])
        inner_vals, inner = vals[1:-1], lens[1:-1]  # the first and last runs are cut by the horizon
        assert inner.size > 50
        assert set(inner[inner_vals == 1].tolist()) == {16} and set(inner[inner_vals == 0].tolist()) == {25}
        assert lens[0] <= (16 if vals[0] else 25) and lens[-1] <= (16 if vals[-1] else 25)
    assert rec.meta["event_toggles"] == [int(np.count_nonzero(np.diff(S[:, k]))) for k in range(S.shape[1])]


# -- stationary start ------------------------------------------------------------------------------
@pytest.mark.parametrize("m, cv", [(4.0, 0.7), (12.5, 1.2)])
def test_residual_has_the_equilibrium_law(m, cv):
    """P(R = r) = P(H >= r) / E[H], against a large sample of H (KS distance, 99.9 %)."""
    rng = np.random.default_rng(11)
    n_r, n_h = 100_000, 2_000_000
    h = draw_holding("lognormal", m, cv, rng, n_h)
    r = draw_residual("lognormal", m, cv, rng, n_r)
    top = int(max(h.max(), r.max()))
    cdf = np.cumsum(residual_pmf(h, top))
    emp = np.cumsum(np.bincount(r, minlength=top + 1)[1:]) / n_r
    ks = np.abs(emp - cdf).max()
    bound = 1.95 * np.sqrt(1 / n_r + 1 / n_h)  # two-sample KS at 99.9 %, for the estimated law
    assert ks < bound, (ks, bound)
    # teeth: the renewal start (first period ~ H) is far from it
    emp_h = np.cumsum(np.bincount(h[:n_r], minlength=top + 1)[1:]) / n_r
    assert np.abs(emp_h - cdf).max() > 5 * bound


@pytest.mark.parametrize("law", ["deterministic", "lognormal"])
def test_stationary_from_slot_zero(law):
    """Across many independent chains, P(on at t) = pi and P(toggle at t -> t + 1) = 2 / (m_on + m_off)
    at every slot t from 0, not just in the long run. A renewal start (all periods beginning at
    slot 0) would show deterministic waves in both."""
    k, slots = 3000, 40
    eps_on, eps_off = np.full(k, 0.04), np.full(k, 0.0625)
    _, S = sample_activity(eps_on, eps_off, np.zeros((1, k)), slots, 4, holding=law, holding_cv=0.6)
    pi = float(stationary_on(0.04, 0.0625)[()])
    rate = 2 / (25 + 16)
    z = stats.norm.ppf(1 - (1 - LEVEL) / (2 * 2 * slots))  # Bonferroni over both quantities and all t
    occ = S.mean(axis=1)
    assert np.all(np.abs(occ - pi) <= z * np.sqrt(pi * (1 - pi) / k)), occ
    tog = (np.diff(S, axis=0) != 0).mean(axis=1)
    assert np.all(np.abs(tog - rate) <= z * np.sqrt(rate * (1 - rate) / k)), tog
    if law == "deterministic":
        for j in range(20):
            vals, lens = runs(S[:, j])
            assert all(n == (16 if v else 25) for v, n in zip(vals[1:-1], lens[1:-1], strict=True))


# -- long-run activity, every law ------------------------------------------------------------------
@pytest.mark.parametrize("law", ["geometric", "deterministic", "lognormal"])
def test_long_run_activity_every_law(law):
    """P(w_d = 1) = 1 - prod_k (1 - pi_k p_dk) and P(S_k = 1) = pi_k whatever the holding law (means kept)."""
    sc = preset("paper").override(
        {"events.eps_on": [0.25, 0.125, 0.5], "events.eps_off": [0.5, 0.25, 0.125], "events.holding": law}
    )
    recs = [simulate(sc, make_policy("random"), slots=2000, seed=s, full=True) for s in range(6)]
    world_eps = recs[0].meta
    p_dev = device_activity_probability(world_eps["eps_on"], world_eps["eps_off"], world_eps["activation"])
    p_evt = event_on_probability(world_eps["eps_on"], world_eps["eps_off"])
    d, k = p_dev.size, p_evt.size
    level = 1 - (1 - LEVEL) / (d + k)
    for j in range(d):
        ci = t_interval([r.arrays["W"][:, j].mean() for r in recs], level)
        assert ci.contains(p_dev[j]), (law, j, ci, p_dev[j])
    for j in range(k):
        ci = t_interval([r.arrays["S"][:, j].mean() for r in recs], level)
        assert ci.contains(p_evt[j]), (law, j, ci, p_evt[j])


# -- the geometric law is today's code, draw for draw ---------------------------------------------------
def old_sample_activity(eps_on, eps_off, activation, slots, seed):
    """sample_activity before holding laws existed (the reference)."""
    rng = stream(seed, "predictor")
    eps_on = np.asarray(eps_on, float)
    eps_off = np.asarray(eps_off, float)
    k = eps_on.size
    s = rng.random(k) < stationary_on(eps_on, eps_off)
    S = np.empty((slots, k), dtype=bool)
    u = rng.random((slots, k))
    for t in range(slots):
        S[t] = s
        s = s ^ (u[t] < np.where(s, eps_off, eps_on))
    W = rng.random((slots, np.asarray(activation).shape[0])) < activation_probability(S, activation)
    return W.astype(np.int8), S.astype(np.int8)


def test_sample_activity_geometric_unchanged():
    p = np.random.default_rng(0).random((6, 3))
    eps_on, eps_off = [0.04, 0.1, 0.3], [0.0625, 0.2, 0.0]
    for seed in (0, 5):
        ref = old_sample_activity(eps_on, eps_off, p, 700, seed)
        for got in (sample_activity(eps_on, eps_off, p, 700, seed),
                    sample_activity(eps_on, eps_off, p, 700, seed, holding="geometric", holding_cv=2.0)):
            assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])


def test_event_chain_geometric_unchanged():
    """Toggle times are the cumulative sums of the old alternating blocks of rng.geometric."""
    eps_on, eps_off = 0.04, 0.0625
    for kw in ({}, {"holding": "geometric", "holding_cv": 3.0}):
        s0, t = toggle_log(eps_on, eps_off, 9, 6000, **kw)
        rng = np.random.default_rng(9)
        assert s0 == bool(rng.random() < eps_on / (eps_on + eps_off))
        ref, state, now = [], s0, 0
        while now < 6000:
            here, there = (eps_off, eps_on) if state else (eps_on, eps_off)
            for h in rng.geometric(np.array([here, there] * 32)).tolist():
                now += h
                ref.append(now)
            # 64 toggles: back in the same state
        assert t.tolist() == [x for x in ref if x < 6000]


# -- scenario validation, exact-analysis guard, CLI --------------------------------------------------
@pytest.mark.parametrize(
    "changes, field, words",
    [
        ({"events.holding": "deterministic", "events.eps_off": [0.0625, 0.06, 0.0625]}, "events.eps_off[1]",
         'holding = "deterministic" needs 1/eps_off to be a whole number of slots, got 1/0.06 = 16.67; use e.g. 0.0625 (16 slots)'),
        ({"events.holding": "deterministic", "events.eps_on": [0.3, 0.04, 0.04]}, "events.eps_on[0]", "whole number"),
        ({"events.holding_cv": 0.0}, "events.holding_cv", "must be > 0"),
        ({"events.holding": "lognormal", "events.holding_cv": -1.0}, "events.holding_cv", "must be > 0"),
        ({"events.holding": "lognormal", "events.eps_off": [0.0, 0.0625, 0.0625]}, "events.eps_off[0]",
         'only under holding = "geometric"'),
        ({"events.holding": "weibull"}, "events.holding", "must be one of"),
    ],
)
def test_validation_errors_are_one_line_naming_the_field(changes, field, words):
    errs = errors_of(changes)
    assert any(e.startswith(field + ":") and words in e for e in errs), errs
    assert all("\n" not in e for e in errs)


def test_valid_holding_scenarios():
    det = preset("paper").override({"events.holding": "deterministic"})  # 1/0.04 = 25 and 1/0.0625 = 16 slots
    assert (det.events.holding, det.events.eps_on, det.events.eps_off) == ("deterministic", (0.04,) * 3, (0.0625,) * 3)
    logn = preset("paper").override({"events.holding": "lognormal", "events.holding_cv": 2.0})
    assert (logn.events.holding, logn.events.holding_cv) == ("lognormal", 2.0)
    # an absorbing state is fine under the geometric law: pi_0 = eps_on / (eps_on + 0) = 1, so event 0 is on
    # from slot 0 and never leaves, while the other events still switch
    absorbing = preset("paper").override({"events.eps_off": [0.0, 0.0625, 0.0625]})
    assert absorbing.events.eps_off == (0.0, 0.0625, 0.0625)
    S = simulate(absorbing, make_policy("random"), slots=500, seed=3, full=True).arrays["S"]
    assert S[:, 0].all() and all(np.diff(S[:, k]).any() for k in (1, 2))


def test_exact_analysis_refuses_non_markov_events():
    from analysis.markov_exact import exact_aoi, serve_all_bound

    sc = preset("paper").override({"events.holding": "lognormal"})
    with pytest.raises(DesimError, match="assumes Markov events"):
        exact_aoi(sc, "random")
    with pytest.raises(DesimError, match="assumes Markov events"):
        serve_all_bound(sc)


def test_simulate_cli_with_deterministic_holding(tmp_path, capsys):
    f = tmp_path / "det.toml"
    f.write_text('base = "paper"\n[events]\nholding = "deterministic"\n')
    assert main(["simulate", "-s", str(f), "-p", "greedy", "-n", "300", "--seed", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    # the command ran the file's deterministic law: its summary is that of the same run made here, and not
    # that of the geometric law the file's base has
    from desim_uav.metrics import summarize

    det = summarize(simulate(preset("paper").override({"events.holding": "deterministic"}), make_policy("greedy"),
                             slots=300, seed=1))
    geo = summarize(simulate("paper", make_policy("greedy"), slots=300, seed=1))
    for key in ("ergodic_age", "ergodic_power_w", "accumulative_regret", "deliveries"):
        assert out[key] == det[key], key
    assert (out["ergodic_age"], out["deliveries"]) != (geo["ergodic_age"], geo["deliveries"])
    assert (out["scenario"], out["slots"], out["seed"], out["policy"]) == ("det", 300, 1, "greedy")
