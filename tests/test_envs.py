"""RL adapters: API checkers, determinism, and no second copy of the dynamics."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

import desim_uav.envs  # noqa: E402,F401  (registers the id)
from desim_uav.envs import UavAoIEnv, UavAoIParallelEnv  # noqa: E402
from desim_uav.envs.features import decode, encode_action, n_actions  # noqa: E402
from desim_uav.simulation import simulate  # noqa: E402
from policies import make_policy  # noqa: E402


def test_registered_and_gymnasium_checker_passes():
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make("desim_uav/UavAoI-v0", scenario="paper", horizon=40)
    assert isinstance(env.action_space, gymnasium.spaces.Discrete)
    assert env.action_space.n == n_actions(10) == 55
    check_env(env.unwrapped)


def test_pettingzoo_checkers_pass():
    from pettingzoo.test import parallel_api_test, parallel_seed_test

    env = UavAoIParallelEnv(scenario="paper", horizon=50)
    assert env.possible_agents == ["uav_0", "uav_1"]
    parallel_api_test(env, num_cycles=200)
    parallel_seed_test(lambda: UavAoIParallelEnv(scenario="paper", horizon=50), num_cycles=120)
    env.reset(seed=0)
    assert env.state().shape == env.state_space.shape


def test_action_encoding_roundtrip():
    for dev in range(-1, 10):
        for mv in range(5):
            assert decode(encode_action(dev, mv)) == (dev, mv)


@pytest.mark.parametrize("predictor", ["stationary", "fa"])
def test_gym_env_drives_the_same_simulation(predictor):
    """Greedy's actions fed through the adapter give exactly simulate()'s record."""
    env = UavAoIEnv(scenario="paper", predictor=predictor, horizon=400)
    env.reset(seed=3)
    core = env.core
    run_seed = core.sim.world.seed
    policy = make_policy("greedy")
    policy.reset(run_seed, __import__("desim_uav.simulation", fromlist=["x"]).policy_context(core.sim.world))
    rewards = []
    done = False
    while not done:
        action, _ = policy.predict(core.obs)
        for dev, mv in action.tolist():
            _, r, term, done, info = env.step(encode_action(dev, mv))
        rewards.append(r)
        assert not term
    ref = simulate("paper", make_policy("greedy"), slots=400, seed=run_seed, predictor=predictor)
    for key in ("served", "battery", "uav_cell", "aoi_sum", "regret", "power_sum_w"):
        assert np.array_equal(core.sim.record.arrays[key], ref.arrays[key]), key
    # and the reward is eq. (reward_function) on the recorded slot
    from analysis.metrics import series

    np.testing.assert_allclose(rewards, series(ref)["reward"])


def test_masks_and_sequential_decisions():
    env = UavAoIEnv(scenario="paper", horizon=5)
    obs, info = env.reset(seed=0)
    mask = info["action_mask"]
    # UAV 0 starts at the SW depot: west and south are off the grid
    moves_ok = mask.reshape(11, 5)[0]
    assert moves_ok.tolist() == [1, 1, 0, 1, 0]
    obs, r, _, _, info = env.step(encode_action(3, 0))
    assert r == 0.0 and info["uav"] == 1  # the slot waits for UAV 1
    assert not info["action_mask"].reshape(11, 5)[4].any()  # device 3 is taken
    assert obs[-10 + 3] == 1.0  # and the state says so
    _, r, _, _, info = env.step(encode_action(4, 0))
    assert r != 0.0 and info["uav"] == 0 and "mean_aoi" in info


def test_reset_is_deterministic():
    e1, e2 = UavAoIEnv(scenario="paper", horizon=30), UavAoIEnv(scenario="paper", horizon=30)
    o1, _ = e1.reset(seed=7)
    o2, _ = e2.reset(seed=7)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(0)
    for _ in range(40):
        a = int(rng.integers(55))
        s1, s2 = e1.step(a), e2.step(a)
        assert np.array_equal(s1[0], s2[0]) and s1[1] == s2[1]


def test_stable_baselines3_dqn_trains_unchanged():
    sb3 = pytest.importorskip("stable_baselines3")
    env = UavAoIEnv(scenario="paper", horizon=100)
    model = sb3.DQN("MlpPolicy", env, learning_starts=50, buffer_size=1000, seed=0, verbose=0)
    model.learn(total_timesteps=400)
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(int(action))


def test_state_and_mask_follow_the_table_of_features_py():
    """encode_shared / action_mask (list-built for speed) equal the array formulas of the table."""
    from desim_uav.envs.features import action_mask, encode_shared
    from desim_uav.scenario import load_scenario
    from desim_uav.simulation import Simulation
    from desim_uav.world import build_world

    sc = load_scenario("paper").override({"uav.battery_quanta": 60})  # short charges: away UAVs occur
    sim = Simulation(build_world(sc, 4), make_policy("random"), 400, predictor="fa")
    obs = sim.start()
    rng = np.random.default_rng(0)
    d, u = sc.devices.count, sc.uav.count
    away_seen = 0
    while not sim.done:
        ref = np.concatenate([
            obs.aoi / sc.aoi.a_max, np.clip(obs.prob, 0, 1), (obs.uav_cell / (sc.grid.cells - 1)).ravel(),
            np.clip(obs.delta / sc.uav.battery_quanta, 0, 1), obs.away, np.zeros(u + d),
        ]).astype(np.float32)
        np.testing.assert_array_equal(encode_shared(obs, sc.aoi.a_max, sc.grid.cells, sc.uav.battery_quanta), ref)
        taken = list(rng.choice(d, size=rng.integers(0, 3), replace=False))
        for turn in range(u):
            moves = np.array([1, 0, 0, 0, 0], bool) if obs.away[turn] else obs.valid_moves[turn]
            devices = np.ones(d + 1, bool)
            devices[[t + 1 for t in taken]] = False
            want = (devices[:, None] & moves[None, :]).ravel().astype(np.int8)
            np.testing.assert_array_equal(action_mask(obs, turn, taken, d), want)
        away_seen += int(obs.away.any())
        acts = np.array([[-1, int(np.flatnonzero(obs.valid_moves[k])[0])] for k in range(u)])
        sim.act(acts)  # the same Observation object is refreshed for the next slot
    assert away_seen > 0
