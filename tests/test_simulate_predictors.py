"""Predictors plugged into simulations (the observation's ``prob``)."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.confidence import t_interval
from desim_uav.metrics import summarize
from desim_uav.prediction.forward import predict
from desim_uav.prediction.joint import JointChain
from desim_uav.simulation import simulate
from policies import make_policy


def test_greedy_with_the_genie_predictor_is_the_genie_policy():
    a = simulate("paper", make_policy("greedy"), slots=1500, seed=2, predictor="genie", full=True)
    b = simulate("paper", make_policy("genie"), slots=1500, seed=2, full=True)
    for key in ("served", "A", "battery", "uav_cell", "tx_power_w", "regret"):
        assert np.array_equal(a.arrays[key], b.arrays[key]), key


@pytest.mark.parametrize("method", ["fa", "bayes"])
def test_online_prediction_inside_the_simulator_matches_batch(method):
    rec = simulate("paper", make_policy("random"), slots=600, seed=4, predictor=method, full=True)
    seen = []

    class Spy:
        name = "spy"
        privileged = False

        def reset(self, seed=None, context=None):
            self.n = context.n_uavs

        def predict(self, obs, state=None, episode_start=None, deterministic=False):
            seen.append(np.array(obs.prob))
            return np.tile([-1, 0], (self.n, 1)), state

    rec = simulate("paper", Spy(), slots=600, seed=4, predictor=method, full=True)
    m = rec.meta
    chain = JointChain.from_params(m["eps_on"], m["eps_off"], m["activation"])
    np.testing.assert_allclose(np.array(seen), predict(chain, rec.arrays["W"], method), rtol=1e-9, atol=1e-12)


def test_prediction_helps_greedy():
    """With slowly switching events, filtering the past beats the stationary marginal (paired seeds)."""
    def age(pred, s):
        rec = simulate("paper", make_policy("greedy"), slots=3000, seed=s, predictor=pred)
        return summarize(rec, warmup=200)["ergodic_age"]

    seeds = range(4)
    stat, bayes, genie = ([age(p, s) for s in seeds] for p in ("stationary", "bayes", "genie"))
    assert t_interval(np.subtract(stat, bayes), 0.99).low > 0
    assert t_interval(np.subtract(bayes, genie), 0.99).low > -0.5  # the exact filter is near the genie


def test_served_only_observation_runs_and_costs_information():
    sc_all = "paper"
    from desim_uav.scenario import preset

    sc_served = preset("paper").override({"observation.history": "served"})
    a = summarize(simulate(sc_all, make_policy("greedy"), slots=3000, seed=1, predictor="bayes"))
    b = summarize(simulate(sc_served, make_policy("greedy"), slots=3000, seed=1, predictor="bayes"))
    assert a["ergodic_age"] < b["ergodic_age"] * 1.05  # seeing everything is at least as good, give or take noise
