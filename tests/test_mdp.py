"""The exact MDP optimum (analysis.mdp) held to the simulator, and the baselines held to it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from analysis import simulate
from analysis.confidence import t_interval
from analysis.mdp import OptimalPolicy, discounted_return, horizon_for, solve
from desim_uav.errors import DesimError
from desim_uav.metrics import series
from desim_uav.scenario import load_scenario
from desim_uav.world import build_world
from policies import make_policy

SMALL = load_scenario(str(Path(__file__).resolve().parents[1] / "scenarios" / "mdp_small.toml"))
GAMMA = 0.95


@pytest.fixture(scope="module")
def solved():
    return solve(SMALL, gamma=GAMMA)


def returns(policy_factory, seeds):
    T = horizon_for(GAMMA)
    return np.array([
        discounted_return(series(simulate(SMALL, policy_factory(), slots=T, seed=s))["reward"], GAMMA) for s in seeds
    ])


def test_optimal_policy_reaches_v_star_in_the_simulator(solved):
    """The Bellman model and the SimPy model agree: simulated return of the VI policy ~ V*(s0)."""
    v0 = solved.start_value(tuple(build_world(SMALL).start_cells[0]))
    ci = t_interval(returns(lambda: OptimalPolicy(solved), range(150)), 0.999)
    assert ci.contains(v0), (ci, v0)
    assert ci.half_width < 0.02 * abs(v0)  # and the check is tight


def test_no_baseline_beats_the_optimum(solved):
    """Each baseline's expected return is at most V*(s0), and on this instance each is measurably below the
    optimum's: 99.9 % paired intervals over 150 seeds (measured: genie 1.09 +- 0.29, greedy 21.1 +- 1.6,
    random 32.3 +- 1.4 below it)."""
    v0 = solved.start_value(tuple(build_world(SMALL).start_cells[0]))
    seeds = range(150)
    best = returns(lambda: OptimalPolicy(solved), seeds)
    for name in ("genie", "greedy", "random"):
        other = returns(lambda name=name: make_policy(name), seeds)
        assert t_interval(other, 0.999).low < v0, name  # no policy's mean return above V*(s0)
        diff = t_interval(best - other, 0.999)  # paired: same seeds, same traffic
        assert diff.low > 0, (name, diff)


def test_value_iteration_converged(solved):
    assert solved.sweeps < 20_000
    assert solved.p_w.sum() == pytest.approx(1.0)
    # every reward is <= -1 (each AoI is >= 1 and power and regret only subtract), so V* <= -1 / (1 - gamma)
    assert solved.values.max() <= -1 / (1 - GAMMA)
    # the stopping rule ||V_k+1 - V_k|| < tol (1 - gamma) / gamma puts V within tol = 1e-8 of V*: a solve run
    # 1000x further agrees to that bound
    tighter = solve(SMALL, gamma=GAMMA, tol=1e-11)
    assert tighter.sweeps > solved.sweeps
    assert np.abs(solved.values - tighter.values).max() <= 1e-8 + 1e-11


def test_instance_limits_are_clear():
    from desim_uav.scenario import load_scenario

    sc = load_scenario(SMALL)
    with pytest.raises(DesimError, match="one UAV"):
        solve(sc.override({"uav.count": 2}))
    with pytest.raises(DesimError, match="memoryless"):
        solve(sc.override({"events.eps_on": [0.1, 0.2], "events.eps_off": [0.2, 0.1]}))
    with pytest.raises(DesimError, match="battery"):
        solve(sc.override({"uav.battery_j": 10000.0, "uav.battery_quanta": 200}))
