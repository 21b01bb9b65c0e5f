"""Traffic predictors: forward lattice vs brute force and hmmlearn, calibration, EM recovery, LSTM."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from desim_uav.errors import DesimError
from desim_uav.prediction import forward as fw
from desim_uav.prediction.fit import baum_welch, match_events
from desim_uav.prediction.forward import OnlineFilter, fa_table, forward, predict
from desim_uav.prediction.joint import JointChain, state_bits
from desim_uav.prediction.kpi import classification, mse_over_time
from desim_uav.prediction.synthetic import sample_activity


def random_chain(rng, k, d, strong=False):
    p = np.where(rng.random((d, k)) < 0.5, rng.uniform(0.8, 1, (d, k)), 0.0) if strong else rng.random((d, k))
    return JointChain.from_params(rng.uniform(0.05, 0.5, k), rng.uniform(0.05, 0.5, k), p)


def brute_force_alpha(ch: JointChain, w: np.ndarray) -> np.ndarray:
    """P(S(t), W(0..t)) by summing over every state sequence (eq. (alpha_equation) unrolled)."""
    P = ch.dense_transition()
    out = np.zeros((len(w), ch.n_states))

    def emis(s, row):
        return np.prod(np.where(row == 1, ch.q[s], 1 - ch.q[s]))

    for t in range(len(w)):
        for seq in itertools.product(range(ch.n_states), repeat=t + 1):
            pr = ch.init[seq[0]] * emis(seq[0], w[0])
            for i in range(1, t + 1):
                pr *= P[seq[i - 1], seq[i]] * emis(seq[i], w[i])
            out[t, seq[-1]] += pr
    return out


@pytest.mark.parametrize("k, d, t", [(1, 3, 7), (2, 4, 6)])
def test_forward_lattice_against_brute_force(k, d, t):
    rng = np.random.default_rng(k)
    ch = random_chain(rng, k, d)
    w = (rng.random((t, d)) < 0.5).astype(int)
    alpha = brute_force_alpha(ch, w)
    res = forward(ch, w)
    np.testing.assert_allclose(res["filtered"], alpha / alpha.sum(axis=1, keepdims=True), rtol=1e-10)
    assert res["loglik"] == pytest.approx(np.log(alpha[-1].sum()), rel=1e-12)
    # the predictive rows: pred_0 is the stationary law, pred_t = filtered_{t-1} P
    np.testing.assert_allclose(res["pred"][0], ch.init)
    np.testing.assert_allclose(res["pred"][1:], res["filtered"][:-1] @ ch.dense_transition(), rtol=1e-12)


def test_stationary_law_is_invariant():
    ch = random_chain(np.random.default_rng(0), 4, 3)
    np.testing.assert_allclose(ch.init @ ch.dense_transition(), ch.init, atol=1e-15)  # pi P = pi
    np.testing.assert_allclose(ch.dense_transition().sum(axis=1), 1.0)


@pytest.mark.parametrize("k", [1, 2, 3, 5, 7])
def test_kronecker_propagation_equals_dense(k):
    ch = random_chain(np.random.default_rng(k), k, 2)
    x = np.random.default_rng(1).random((3, ch.n_states))
    np.testing.assert_allclose(ch.propagate(x), x @ ch.dense_transition(), rtol=1e-12)


@pytest.mark.parametrize("implementation", ["log", "scaling"])
def test_against_hmmlearn_categorical_hmm(implementation):
    hmm = pytest.importorskip("hmmlearn.hmm")
    rng = np.random.default_rng(3)
    ch = random_chain(rng, 2, 4)
    w = (rng.random((300, 4)) < 0.4).astype(int)
    # the same joint chain as a CategoricalHMM: symbol = sum_d w_d 2^d
    symbols = (w * (1 << np.arange(4))).sum(axis=1)
    all_w = ((np.arange(16)[:, None] >> np.arange(4)) & 1).astype(bool)
    emission = np.prod(np.where(all_w[None], ch.q[:, None, :], 1 - ch.q[:, None, :]), axis=2)
    model = hmm.CategoricalHMM(n_components=ch.n_states, n_features=16, implementation=implementation, init_params="", params="")
    model.startprob_ = ch.init
    model.transmat_ = ch.dense_transition()
    model.emissionprob_ = emission
    X = symbols.reshape(-1, 1)
    ours = forward(ch, w)
    assert ours["loglik"] == pytest.approx(model.score(X), rel=1e-10)
    for t in (0, 1, 17, 299):  # the smoothed posterior at a prefix's last slot is the filter
        _, post = model.score_samples(X[: t + 1])
        np.testing.assert_allclose(ours["filtered"][t], post[-1], atol=1e-10)


def test_scan_equals_sequential(monkeypatch):
    rng = np.random.default_rng(4)
    ch = random_chain(rng, 3, 6)
    w = (rng.random((3000, 6)) < 0.4).astype(int)
    a = forward(ch, w)
    monkeypatch.setattr(fw, "SCAN_LIMIT", 0)
    b = forward(ch, w)
    np.testing.assert_allclose(a["pred"], b["pred"], atol=1e-12)
    assert a["loglik"] == pytest.approx(b["loglik"], rel=1e-12)


@pytest.mark.parametrize("method", ["fa", "bayes"])
def test_online_equals_batch(method):
    rng = np.random.default_rng(5)
    ch = random_chain(rng, 3, 5)
    w = (rng.random((400, 5)) < 0.4).astype(int)
    seen = rng.random((400, 5)) < 0.5
    for mask in (None, seen):
        f = OnlineFilter(ch, method)
        online = []
        for t in range(400):
            online.append(f.prob().copy())
            f.update(w[t], None if mask is None else mask[t])
        np.testing.assert_allclose(np.array(online), predict(ch, w, method, seen=mask), rtol=1e-9, atol=1e-12)


def test_online_filter_likelihoods_kept_per_pattern_change_nothing(monkeypatch):
    """The emission likelihoods kept per activity pattern (shared by the filters of one chain object) give
    bit for bit what computing them every slot gives."""
    w = np.random.default_rng(9).random((300, 4)) < 0.3  # at most 16 patterns: almost every slot reuses a kept one
    runs = []
    for limit in (fw.LIKELIHOOD_PATTERNS, 0):
        monkeypatch.setattr(fw, "LIKELIHOOD_PATTERNS", limit)
        ch = random_chain(np.random.default_rng(8), 3, 4)  # the same chain, a fresh object: nothing kept yet
        for _ in range(2):  # a second filter of the same chain starts from the first one's patterns
            f = OnlineFilter(ch, "bayes")
            out = []
            for t in range(300):
                f.update(w[t])
                out.append(f.prob().copy())
            runs.append(np.array(out))
        assert len(f._lik) == (len({row.tobytes() for row in w}) if limit else 0)
    for run in runs[1:]:
        assert np.array_equal(run, runs[0])


def test_fa_is_eq_activation_t_1():
    ch = random_chain(np.random.default_rng(6), 2, 3)
    table = fa_table(ch)
    bits = state_bits(2)
    for s in range(4):
        expect = 1 - np.prod(
            [
                (1 - ch.eps_on[k] + ch.eps_on[k] * (1 - ch.activation[:, k]))
                if bits[s, k] == 0
                else (ch.eps_off[k] + (1 - ch.eps_off[k]) * (1 - ch.activation[:, k]))
                for k in range(2)
            ],
            axis=0,
        )
        np.testing.assert_allclose(table[s], expect)
    # and it is exact given the state: FA with S* = S(t-1) equals P(w(t) = 1 | S(t-1))
    P = ch.dense_transition()
    np.testing.assert_allclose(table, P @ ch.q, rtol=1e-12)


def test_exact_filter_is_calibrated():
    rng = np.random.default_rng(7)
    ch = random_chain(rng, 3, 6)
    w, _ = sample_activity(ch.eps_on, ch.eps_off, ch.activation, 60000, 3)
    prob = predict(ch, w, "bayes").ravel()
    act = w.ravel().astype(float)
    edges = np.linspace(0, 1, 11)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        m = (prob >= lo) & (prob < hi)
        if m.sum() < 500:
            continue
        # within a bin, outcomes are Bernoulli(prob): the mean outcome matches the mean prediction. 4.5 se:
        # 99.9 % over the 10 bins (z = 3.9), times 1.15, the sd of these z-scores over 20 other traces
        # (the devices of one slot are correlated through S(t), which the Bernoulli se ignores)
        se = np.sqrt(np.mean(prob[m] * (1 - prob[m])) / m.sum())
        assert abs(act[m].mean() - prob[m].mean()) < 4.5 * se, (lo, hi)


@pytest.mark.parametrize("preset, reading, claim_holds", [
    ("paper", "previous", True), ("paper", "current", False), ("paper-slow", "current", True),
])
def test_fa_mse_below_half_percent_after_a_dozen_slots(preset, reading, claim_holds):
    """Fig. 4a's claim for D = 7 and 10 (docs/MODEL.md#mse-reference): on `paper` it holds against
    P(w(t) | S(t-1)), while against P(w(t) | S(t)) the unforeseeable flips leave a floor of about 5 %;
    only the slow events of `paper-slow` meet it under that reading."""
    from desim_uav.prediction.kpi import truth_given_current_state, truth_given_previous_state
    from desim_uav.scenario import preset as load_preset
    from desim_uav.world import build_world

    for d in (7, 10):
        world = build_world(load_preset(preset).override({"devices.count": d}))
        eps_on, eps_off, p = world.eps_on, world.eps_off, world.activation
        ch = JointChain.from_params(eps_on, eps_off, p)
        curves = []
        for s in range(60):
            w, S = sample_activity(eps_on, eps_off, p, 300, s)
            truth = (truth_given_previous_state(S, p, eps_on, eps_off) if reading == "previous"
                     else truth_given_current_state(S, p))
            curves.append(mse_over_time(truth, predict(ch, w, "fa")))
        curve = np.mean(curves, axis=0)
        if reading == "current":
            assert curve[0] > 0.02  # high at first, as in Fig. 4a
        assert (curve[12:].mean() < 0.005) == claim_holds, curve[12:].mean()


def test_both_mse_readings_against_brute_force():
    """Each truth by enumeration of the joint event states, each MSE as a plain double loop."""
    from itertools import product

    from desim_uav.prediction.kpi import (
        both_mse,
        truth_given_current_state,
        truth_given_previous_state,
    )

    rng = np.random.default_rng(4)
    eps_on, eps_off = np.array([0.2, 0.05, 0.5]), np.array([0.1, 0.3, 0.25])
    p = rng.uniform(0, 1, (4, 3))
    S = rng.random((9, 3)) < 0.5
    prob = rng.random((9, 4))

    def q(s):  # P(w_d = 1 | S = s): each device silent only if every on-event failed to activate it
        return np.array([1 - np.prod([(1 - p[d, k]) if s[k] else 1.0 for k in range(3)]) for d in range(4)])

    def q_next(s_prev):  # sum over S(t) of P(S(t) | S(t-1)) P(w(t) = 1 | S(t))
        total = np.zeros(4)
        for s in product((0, 1), repeat=3):
            pr = np.prod([(1 - eps_off[k] if s[k] else eps_off[k]) if s_prev[k] else
                          (eps_on[k] if s[k] else 1 - eps_on[k]) for k in range(3)])
            total += pr * q(s)
        return total

    now = np.array([q(s) for s in S])
    prev = np.array([q_next(s) for s in S[:-1]])
    np.testing.assert_allclose(truth_given_current_state(S, p), now, atol=1e-12)
    got_prev = truth_given_previous_state(S, p, eps_on, eps_off)
    assert np.all(np.isnan(got_prev[0]))
    np.testing.assert_allclose(got_prev[1:], prev, atol=1e-12)
    rows = slice(3, 9)
    brute_now = sum((now[t, d] - prob[t, d]) ** 2 for t in range(3, 9) for d in range(4)) / 24
    brute_prev = sum((prev[t - 1, d] - prob[t, d]) ** 2 for t in range(3, 9) for d in range(4)) / 24
    got = both_mse(S, p, eps_on, eps_off, prob, rows)
    assert got["mse_vs_current_state"] == pytest.approx(brute_now, rel=1e-12)
    assert got["mse_vs_previous_state"] == pytest.approx(brute_prev, rel=1e-12)
    # over all rows the previous-state reading skips row 0
    brute_all = sum((prev[t - 1, d] - prob[t, d]) ** 2 for t in range(1, 9) for d in range(4)) / 32
    assert both_mse(S, p, eps_on, eps_off, prob)["mse_vs_previous_state"] == pytest.approx(brute_all, rel=1e-12)


def test_em_recovers_parameters_up_to_relabelling():
    p = np.array([[0.9, 0.0], [0.8, 0.1], [0.7, 0.6], [0.0, 0.9], [0.1, 0.8], [0.5, 0.5]])
    true = JointChain.from_params([0.1, 0.2], [0.3, 0.15], p)
    w, _ = sample_activity(true.eps_on, true.eps_off, p, 12000, 5)
    # shuffle which event is which in the start: the fit must still find them
    res = baum_welch(w, 2, n_init=2, seed=1, max_iter=150)
    assert np.all(np.diff(res.history) > -1e-6 * abs(res.history[0]))  # EM never decreases the likelihood
    fitted, perm = match_events(res.chain, true)
    # tolerances: 4 sd of the estimates over 25 traces of this model (sample seeds 100-124, same fit
    # settings): sd(eps_on) = (0.0029, 0.0056), sd(eps_off) = (0.0100, 0.0043), means within 0.002 of
    # the truth; the largest p_dk error had mean 0.017, sd 0.004 (largest seen 0.024)
    assert np.all(np.abs(fitted.eps_on - true.eps_on) <= [0.012, 0.023]), fitted.eps_on
    assert np.all(np.abs(fitted.eps_off - true.eps_off) <= [0.04, 0.018]), fitted.eps_off
    assert np.abs(fitted.activation - p).max() < 0.017 + 4 * 0.004, fitted.activation


def test_kpis_by_hand():
    w = np.array([[1, 1, 0, 0, 1]])
    y = np.array([[1, 0, 0, 1, 1]])
    k = classification(w, y)
    assert k["confusion"] == [[2, 1], [1, 1]]  # rows actual (active, silent), columns predicted
    assert k["accuracy"] == pytest.approx(3 / 5)
    assert k["active"]["precision"] == pytest.approx(2 / 3) and k["active"]["recall"] == pytest.approx(2 / 3)
    assert k["silent"]["precision"] == pytest.approx(1 / 2) and k["silent"]["f1"] == pytest.approx(1 / 2)


def test_shape_errors_are_clear():
    ch = random_chain(np.random.default_rng(0), 2, 3)
    with pytest.raises(DesimError, match="has shape .* but the model has 3 devices"):
        forward(ch, np.zeros((10, 4)))
    with pytest.raises(DesimError, match="expected activation D x K"):
        JointChain.from_params([0.1, 0.2], [0.1], np.ones((3, 2)))
    impossible = JointChain.from_params([0.1], [0.1], np.zeros((2, 1)))
    with pytest.raises(DesimError, match="slot 3: the observed activity is impossible"):
        forward(impossible, np.array([[0, 0]] * 3 + [[1, 0]]))


def test_forward_predictors_of_one_traffic_model_share_one_chain():
    """The chain (and so its filters' kept tables) is one per traffic model, whichever world object holds it."""
    from desim_uav.prediction.base import make_predictor
    from desim_uav.scenario import preset
    from desim_uav.world import build_world

    chains = []
    for world in (build_world(preset("paper")), build_world(preset("paper")), build_world(preset("paper-slow"))):
        p = make_predictor("fa")
        p.reset(world)
        chains.append(p._filter.chain)
    assert chains[0] is chains[1]
    assert chains[2] is not chains[0]
    assert not np.array_equal(chains[2].eps_on, chains[0].eps_on)
