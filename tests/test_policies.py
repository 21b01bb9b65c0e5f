"""The common policy interface and the four baselines."""

from __future__ import annotations

import numpy as np
import pytest

from analysis import simulate
from desim_uav.errors import DesimError
from desim_uav.observation import Observation
from desim_uav.scenario import preset
from desim_uav.simulation import policy_context
from desim_uav.world import build_world
from policies import Policy, make_policy, policy_names, register
from policies.base import move_toward, moves_toward
from policies.greedy import assign
from policies.tdma import split_by_angle, tour


def test_registry():
    assert {"random", "tdma", "greedy", "genie"} <= set(policy_names())
    for name in policy_names():
        p = make_policy(name)
        assert isinstance(p, Policy) and p.name == name
    with pytest.raises(DesimError, match="unknown policy 'nope'; choose one of"):
        make_policy("nope")
    with pytest.raises(DesimError, match="built-in policy has that name"):
        register("greedy")(type("Mine", (Policy,), {}))


def test_a_user_policy_registers_and_runs_by_name():
    from policies import registry

    @register("always-first")
    class AlwaysFirst(Policy):
        def _reset(self, context):
            self._u = context.n_uavs

        def _predict(self, obs, deterministic):
            return np.array([[u, 0] for u in range(self._u)])

    try:
        rec = simulate("paper", "always-first", slots=50, seed=0)
        assert rec.meta["policy"] == "always-first"
        assert (rec.arrays["deliveries"] <= 2).all()
    finally:
        registry._USER.pop("always-first")


def test_simulate_takes_specs_and_feeds_each_policy_its_predictor():
    """A name or name@predictor works in the core's simulate() as on the command line; greedy is fed the
    FA unless told otherwise, greedy-blind the stationary law, and an explicit predictor wins."""
    cases = {("greedy", None): "fa", ("greedy-blind", None): "stationary", ("greedy@bayes", None): "bayes",
             ("greedy", "bayes"): "bayes", ("random", None): "stationary"}
    for (spec, pred), want in cases.items():
        assert simulate("paper", spec, slots=20, seed=1, predictor=pred).meta["predictor"] == want, spec
    # the same run as with the objects, bit for bit
    a = simulate("paper", "greedy@fa", slots=300, seed=3)
    b = simulate("paper", make_policy("greedy"), slots=300, seed=3, predictor="fa")
    for k in a.arrays:
        np.testing.assert_array_equal(a.arrays[k], b.arrays[k], err_msg=k)
    with pytest.raises(DesimError, match="names the predictor 'fa' but --predictor is 'bayes'"):
        simulate("paper", "greedy@fa", slots=20, predictor="bayes")
    with pytest.raises(DesimError, match="unknown policy 'nope'"):
        simulate("paper", "nope", slots=20)


def obs_for(world, t=0, aoi=None, prob=None, active=None):
    d, u = world.n_devices, world.n_uavs
    cells = np.array(world.start_cells)
    return Observation(
        t=t,
        aoi=np.ones(d, np.int64) if aoi is None else np.asarray(aoi),
        prob=np.full(d, 0.5) if prob is None else np.asarray(prob),
        active=active,
        uav_cell=cells,
        uav_xy=(cells - (world.cells - 1) / 2) * 100.0,
        battery=np.full(u, 200),
        delta=np.full(u, 200),
        away=np.zeros(u, bool),
        valid_moves=np.ones((u, 5), bool),
    )


@pytest.mark.parametrize("name", ["random", "tdma", "greedy", "genie"])
def test_predict_convention(name):
    world = build_world(preset("paper"))
    p = make_policy(name)
    p.reset(seed=0, context=policy_context(world))
    action, state = p.predict(obs_for(world, active=np.ones(world.n_devices, bool)), state="s")
    assert state == "s"
    assert action.shape == (world.n_uavs, 2)
    assert np.all((action[:, 0] >= -1) & (action[:, 0] < world.n_devices))
    assert np.all((action[:, 1] >= 0) & (action[:, 1] < 5))


def test_only_privileged_policies_see_the_truth():
    seen = {}

    class Spy(Policy):
        name = "spy"

        def _predict(self, obs, deterministic):
            seen[self.privileged] = obs.active
            return np.tile([-1, 0], (2, 1))

    class PrivSpy(Spy):
        privileged = True

    world = build_world(preset("paper"))
    truth = np.ones(world.n_devices, bool)
    for cls in (Spy, PrivSpy):
        p = cls()
        p.reset(0, policy_context(world))
        p.predict(obs_for(world, active=truth))
    assert seen[False] is None and seen[True] is truth
    # and in a simulation the controller only hands it over to privileged policies
    spy = Spy()
    simulate("paper", spy, slots=3)
    assert seen[False] is None


def test_random_walk_distinct_devices_and_valid_moves():
    rec = simulate("paper", make_policy("random"), slots=3000, seed=0, full=True)
    served = rec.arrays["served"]
    both = served[(served >= 0).all(axis=1)]
    assert np.all(both[:, 0] != both[:, 1])
    assert rec.meta["invalid_moves"] == 0 and rec.meta["duplicate_picks"] == 0
    # uniform scheduling: each device is scheduled with frequency U / D = 0.2, independently in each slot;
    # the bound is the binomial 99.9 % interval, Bonferroni over the 10 devices (0.029 for 3000 slots)
    freq = np.bincount(served.ravel(), minlength=10) / served.shape[0]
    from scipy import stats

    half = stats.norm.ppf(1 - 0.001 / 20) * np.sqrt(0.2 * 0.8 / served.shape[0])
    np.testing.assert_allclose(freq, 0.2, rtol=0, atol=half)


def test_tdma_shares_and_tours():
    world = build_world(preset("paper").override({"devices.count": 13, "uav.count": 3}))
    shares = split_by_angle(world.device_xy, 3)
    assert sorted(len(s) for s in shares) == [4, 4, 5]
    assert sorted(d for s in shares for d in s) == list(range(13))
    for s in shares:
        assert sorted(tour(world.device_cell, s)) == sorted(s)
    rec = simulate(world, make_policy("tdma"), slots=40, full=True)
    # round robin: each UAV cycles through its tour
    for u in range(3):
        col = rec.arrays["served"][:, u]
        n = len(set(col.tolist()))
        assert all(col[t] == col[t + n] for t in range(40 - n))


def test_assignment_is_optimal_not_first_come():
    cost = np.array([[1.0, 2.0], [1.0, 10.0]])  # first-come would give UAV 0 column 0: total 11
    assert assign(cost) == [1, 0]  # total 3
    big = np.random.default_rng(0).random((5, 7))
    from itertools import permutations

    best = min(sum(big[r, p[r]] for r in range(5)) for p in permutations(range(7), 5))
    cols = assign(big)
    assert sum(big[r, cols[r]] for r in range(5)) == pytest.approx(best)


def test_moves_toward_is_move_toward_for_every_pair_of_cells():
    grid = np.array([(x, y) for x in range(7) for y in range(7)])
    for cell in grid.tolist():
        assert moves_toward(cell, grid) == [move_toward(cell, t) for t in grid.tolist()]


def test_greedy_picks_largest_expected_aoi_reduction():
    world = build_world(preset("paper"))
    p = make_policy("greedy")
    p.reset(0, policy_context(world))
    aoi = np.arange(1, 11)
    prob = np.array([0.1, 0.1, 0.1, 0.1, 0.1, 0.9, 0.9, 0.1, 0.5, 0.0])
    # scores A_d * p_d: 0.1 .. 0.5, 5.4, 6.3, 0.8, 4.5, 0 -> devices 6 and 5
    action, _ = p.predict(obs_for(world, aoi=aoi, prob=prob))
    assert sorted(action[:, 0].tolist()) == [5, 6]
    prob[5] = 0.0  # now 8 (4.5) beats every other
    action, _ = p.predict(obs_for(world, aoi=aoi, prob=prob))
    assert sorted(action[:, 0].tolist()) == [6, 8]


def test_genie_never_wastes_a_resource():
    rec = simulate("paper", make_policy("genie"), slots=3000, seed=1, full=True)
    a = rec.arrays
    assert a["regret"].sum() == 0
    for t in range(3000):
        for d in a["served"][t]:
            if d >= 0:
                assert a["W"][t, d] == 1


def test_policy_ordering_on_paper():
    """Paired over common random numbers: with information, AoI improves."""
    from analysis.confidence import t_interval
    from desim_uav.metrics import summarize

    def age(name, seed, predictor=None):
        return summarize(simulate("paper", make_policy(name), slots=3000, seed=seed, predictor=predictor), warmup=200)["ergodic_age"]

    seeds = range(4)
    rw = [age("random", s) for s in seeds]
    genie = [age("genie", s) for s in seeds]
    fa = [age("greedy", s) for s in seeds]  # greedy is fed the FA by default
    blind = [age("greedy-blind", s) for s in seeds]
    diff = lambda a, b: t_interval(np.subtract(a, b), 0.99)  # noqa: E731
    assert diff(genie, rw).high < 0  # the genie beats RW
    assert diff(fa, rw).high < 0  # so does greedy fed by the forward algorithm
    assert diff(blind, fa).low > 0  # greedy on stationary probabilities chases silent devices


@pytest.mark.parametrize("u", [1, 2, 3])
def test_greedy_list_and_numpy_paths_agree(u):
    world = build_world(preset("paper").override({"uav.count": u}))
    rng = np.random.default_rng(u)
    fast, ref = make_policy("greedy"), make_policy("greedy")
    for p in (fast, ref):
        p.reset(0, policy_context(world))
    ref._lists = False
    assert fast._lists
    for _ in range(300):
        # few distinct values: many ties in the scores and in the link costs
        aoi = rng.integers(1, 4, world.n_devices)
        prob = rng.choice([0.0, 0.5, 1.0], world.n_devices)
        cells = rng.integers(0, 3, (u, 2)) * 5
        obs = Observation(
            t=0, aoi=aoi, prob=prob, uav_cell=cells, uav_xy=(cells - 5) * 100.0,
            battery=np.full(u, 200), delta=np.full(u, 200), away=rng.random(u) < 0.3,
            valid_moves=np.ones((u, 5), bool),
        )
        a, _ = fast.predict(obs)
        b, _ = ref.predict(obs)
        np.testing.assert_array_equal(a, b)


def test_greedy_with_many_uavs_finds_the_cheapest_matching():
    """U = 6 (the numpy path only): the chosen devices are the top scores, and the matching's summed
    squared link length equals the brute-force minimum, with fewer devices than UAVs too."""
    from itertools import permutations

    u = 6
    world = build_world(preset("paper").override({"uav.count": u}))
    p = make_policy("greedy")
    p.reset(0, policy_context(world))
    assert not p._lists
    rng = np.random.default_rng(5)
    fewer = 0
    for _ in range(60):
        aoi = rng.integers(1, 6, world.n_devices)
        prob = rng.choice([0.0, 0.3, 1.0], world.n_devices, p=[0.5, 0.2, 0.3])
        cells = rng.integers(0, world.cells, (u, 2))
        away = rng.random(u) < 0.3
        obs = Observation(t=0, aoi=aoi, prob=prob, uav_cell=cells, uav_xy=(cells - 5) * 100.0,
                          battery=np.full(u, 200), delta=np.full(u, 200), away=away,
                          valid_moves=np.ones((u, 5), bool))
        action, _ = p.predict(obs)
        score = aoi * prob
        want = [d for d in sorted(range(world.n_devices), key=lambda d: -score[d])[:u] if score[d] > 0]
        served = [int(d) for d in action[:, 0] if d >= 0]
        assert sorted(served) == sorted(want)
        # (U, D) squared link lengths L^2 + h^2, the BS link for an away UAV
        uxy = (cells - (world.cells - 1) / 2.0) * world.scenario.grid.spacing_m
        dxy = np.asarray(policy_context(world).device_xy, dtype=float)
        link = np.where(away[:, None], (dxy**2).sum(1)[None] + world.scenario.bs.height_m**2,
                        ((dxy[None] - uxy[:, None]) ** 2).sum(2) + world.scenario.uav.height_m**2)
        got = sum(link[v, action[v, 0]] for v in range(u) if action[v, 0] >= 0)
        best = min(sum(link[v, d] for v, d in zip(perm, want, strict=True)) for perm in permutations(range(u), len(want)))
        assert got == pytest.approx(best, rel=1e-12)
        fewer += len(want) < u
    assert fewer > 10  # the fewer-devices-than-UAVs branch was exercised


def test_greedy_ties_go_to_the_lower_index():
    world = build_world(preset("paper"))
    p = make_policy("greedy")
    p.reset(0, policy_context(world))
    action, _ = p.predict(obs_for(world, aoi=np.full(10, 3), prob=np.full(10, 0.5)))
    assert sorted(action[:, 0].tolist()) == [0, 1]
