"""Predictors plugged into simulations (the observation's ``prob``)."""

from __future__ import annotations

import numpy as np
import pytest

from analysis import simulate
from analysis.confidence import t_interval
from desim_uav.metrics import summarize
from desim_uav.prediction.forward import predict
from desim_uav.prediction.joint import JointChain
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
    """Filtering the past beats the stationary marginal, and the exact filter is near the genie (paired seeds)."""
    def age(pred, s):
        rec = simulate("paper", make_policy("greedy"), slots=3000, seed=s, predictor=pred)
        return summarize(rec, warmup=200)["ergodic_age"]

    seeds = range(8)
    stat, bayes, genie = (np.array([age(p, s) for s in seeds]) for p in ("stationary", "bayes", "genie"))
    # 99 % paired intervals over 8 seeds (measured: stationary - bayes 8.2 +- 0.7, bayes - genie 0.67 +- 0.21)
    assert t_interval(stat - bayes, 0.99).low > 0
    assert t_interval(bayes - genie, 0.99).low > 0  # the true activity is worth something over its estimate
    # "near": the filter leaves less than a fifth of the stationary-to-genie gap (measured: 0.08 of it)
    assert t_interval((bayes - genie) - 0.2 * (stat - genie), 0.99).high < 0


def test_served_only_observation_runs_and_costs_information():
    """Seeing only the served devices' activity ages the devices more than seeing all of it (paired seeds)."""
    from desim_uav.scenario import preset

    sc_served = preset("paper").override({"observation.history": "served"})

    def age(sc, s):
        return summarize(simulate(sc, make_policy("greedy"), slots=3000, seed=s, predictor="bayes"), warmup=200)["ergodic_age"]

    seeds = range(8)
    full = np.array([age("paper", s) for s in seeds])
    served = np.array([age(sc_served, s) for s in seeds])
    # 99 % paired interval over 8 seeds (measured: served - all 0.63 +- 0.19)
    assert t_interval(served - full, 0.99).low > 0, (served, full)
