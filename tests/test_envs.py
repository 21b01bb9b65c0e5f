"""RL adapters: API checkers, determinism, and no second copy of the dynamics."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

import desim_uav.envs  # noqa: E402,F401  (registers the id)
from analysis import simulate  # noqa: E402
from desim_uav.envs import UavAoIEnv, UavAoIParallelEnv  # noqa: E402
from desim_uav.envs.features import decode, encode_action, n_actions  # noqa: E402
from desim_uav.scenario import preset  # noqa: E402
from policies import make_policy  # noqa: E402


def test_registered_and_gymnasium_checker_passes():
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make("desim_uav/UavAoI-v0", scenario="paper", horizon=40)
    assert isinstance(env.action_space, gymnasium.spaces.Discrete)
    assert env.action_space.n == n_actions(10) == 55
    check_env(env.unwrapped)


def test_rgb_array_draws_the_slot_and_records_video(tmp_path):
    """render_mode="rgb_array": the checker's render test passes; the frame shows the BS, the four depots,
    one disc per device (green exactly where W(t) is active) and a diamond per UAV at its cell; RecordVideo
    writes a video of an episode."""
    from gymnasium.utils.env_checker import check_env

    from desim_uav.envs.render import _ACTIVE, _BS, _SILENT, _UAVS, BAND_PX, CELL_PX, text_band

    env = gymnasium.make("desim_uav/UavAoI-v0", scenario="paper", horizon=30, render_mode="rgb_array")
    check_env(env.unwrapped)
    _, info = env.reset(seed=4)
    core = env.unwrapped.core
    for _ in range(7):  # a few slots in, so some devices are active and UAVs have moved
        _, _, _, _, info = env.step(int(np.flatnonzero(info["action_mask"])[-1]))
    frame = env.render()
    cells = core.scenario.grid.cells
    assert frame.shape == (cells * CELL_PX + BAND_PX, cells * CELL_PX, 3) and frame.dtype == np.uint8
    # under the grid: the slot and the mean AoI, as text
    band = text_band(f"t {core.obs.t}  AoI {core.obs.aoi.mean():.2f}", cells * CELL_PX)
    assert np.array_equal(frame[-BAND_PX:], band) and (band == _BS).all(-1).sum() > 50
    assert not np.array_equal(band, text_band(f"t {core.obs.t + 1}  AoI {core.obs.aoi.mean():.2f}", band.shape[1]))

    def pixel(cell):  # the centre of a cell (x right, y up)
        return tuple(frame[(cells - 1 - int(cell[1])) * CELL_PX + CELL_PX // 2, int(cell[0]) * CELL_PX + CELL_PX // 2])

    mid = (cells - 1) // 2
    assert pixel((mid, mid)) == (20, 20, 20)  # the BS
    w = core.sim.activity()
    assert any(w) and not all(w)
    uav_cells = {tuple(c) for c in core.obs.uav_cell.tolist()}
    for d, cell in enumerate(core.device_cell.tolist()):
        if tuple(cell) not in uav_cells:
            assert pixel(cell) == (_ACTIVE if w[d] else _SILENT), d
    for u, cell in enumerate(core.obs.uav_cell.tolist()):
        if not core.obs.away[u]:
            assert pixel(cell) in {_UAVS[k] for k in range(core.n_uavs)}
    with pytest.raises(ValueError, match="render_mode"):
        UavAoIEnv(scenario="paper", render_mode="ansi")
    assert UavAoIEnv(scenario="paper", horizon=5).render() is None  # no render mode: nothing drawn

    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    rec = RecordVideo(gymnasium.make("desim_uav/UavAoI-v0", scenario="paper", horizon=8, render_mode="rgb_array"),
                      str(tmp_path / "video"), episode_trigger=lambda e: True, disable_logger=True)
    _, info = rec.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, info = rec.step(int(np.flatnonzero(info["action_mask"])[0]))
        done = term or trunc
    rec.close()
    videos = list((tmp_path / "video").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_pettingzoo_checkers_pass():
    from pettingzoo.test import parallel_api_test, parallel_seed_test

    env = UavAoIParallelEnv(scenario="paper", horizon=50)
    assert env.possible_agents == ["uav_0", "uav_1"]
    parallel_api_test(env, num_cycles=200)
    parallel_seed_test(lambda: UavAoIParallelEnv(scenario="paper", horizon=50), num_cycles=120)
    env.reset(seed=0)
    assert env.state().shape == env.state_space.shape


def test_pettingzoo_aec_factories_and_render_modes():
    """env() / raw_env() give the AEC form: PettingZoo's api_test and render_test (both modes, "human" on a
    backend without a display) pass; a slot of the AEC form is a slot of the parallel env."""
    from pettingzoo.test import api_test, render_test

    from desim_uav.envs import pz_env

    api_test(pz_env.env(scenario="paper", horizon=30), num_cycles=60)
    render_test(lambda render_mode=None: pz_env.env(scenario="paper", horizon=20, render_mode=render_mode))
    aec, par = pz_env.env(scenario="paper", horizon=10), pz_env.parallel_env(scenario="paper", horizon=10)
    aec.reset(seed=3)
    par.reset(seed=3)
    for _ in range(4):
        joint = {a: encode_action(i, 0) for i, a in enumerate(par.agents)}
        _, rewards, *_ = par.step(joint)
        for agent in list(joint):
            aec.step(joint[agent])
        assert aec.rewards["uav_0"] == rewards["uav_0"]
    assert np.array_equal(aec.unwrapped.core.obs.aoi, par.core.obs.aoi)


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
    from desim_uav.metrics import series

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
    assert info["uav"] == 0
    # the slot's reward, eq. (reward_function) on `paper`: -(A-bar + 25 P-bar in nW) - (500 / D) R(t), D = 10
    assert r == pytest.approx(-(info["mean_aoi"] + 25.0 * info["mean_power_w"] * 1e9) - 50.0 * info["regret"], rel=1e-12)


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


# -- the mid-slot state: earlier UAVs at their post-move cells (features.py, docs/MODEL.md#action-space) ----

def _positions(x, d, u):
    return x[2 * d : 2 * d + 2 * u].reshape(u, 2)


@pytest.mark.parametrize("move", range(5))
def test_uav_1_sees_uav_0_after_its_move_and_the_global_state_is_unchanged(move):
    from desim_uav.model.grid import apply_move

    env = UavAoIEnv(scenario="paper", horizon=5)
    x0, _ = env.reset(seed=0)
    core = env.core
    d, u, cells = core.n_devices, core.n_uavs, env.core.scenario.grid.cells
    assert u == 2
    cell0, cell1 = (tuple(c) for c in core.obs.tolist("uav_cell"))
    assert cell0 == (0, 0) and not core.obs.tolist("away")[0]  # SW depot: south and west leave the grid
    before = core.encode(None, ())
    x1, _, _, _, info = env.step(encode_action(-1, move))
    assert info["uav"] == 1
    after, on_grid = apply_move(cell0, move, cells)
    assert on_grid == (move in (0, 1, 3))
    if not on_grid:
        assert after == cell0  # an off-grid move hovers, as the simulator applies it
    want = np.array([after, cell1], dtype=float) / (cells - 1)
    np.testing.assert_array_equal(_positions(x1, d, u), want.astype(np.float32))
    # the rest of the state is the slot's: only the deciding-UAV block moves on
    rest = np.ones(len(x1), bool)
    rest[2 * d : 2 * d + 2] = False
    rest[2 * d + 4 * u : 2 * d + 5 * u] = False
    np.testing.assert_array_equal(x1[rest], x0[rest])
    # the global view is still the state at the slot's start
    np.testing.assert_array_equal(core.encode(None, ()), before)
    np.testing.assert_array_equal(_positions(before, d, u), _positions(x0, d, u))
    _, _, _, _, info = env.step(encode_action(-1, 0))  # the simulator put UAV 0 where the state said
    assert tuple(core.obs.tolist("uav_cell")[0]) == after


def test_an_away_uav_is_shown_where_it_is():
    from desim_uav.envs.features import encode, moved_positions
    from desim_uav.observation import Observation

    cells = np.array([[3, 4], [7, 7]])
    obs = Observation(t=0, aoi=np.ones(3, np.int64), prob=np.full(3, 0.5), active=None, uav_cell=cells,
                      uav_xy=(cells - 5) * 100.0, battery=np.full(2, 9), delta=np.full(2, 9),
                      away=np.array([True, False]), valid_moves=np.ones((2, 5), bool))
    assert moved_positions(obs, [1], 11) == [0.3, 0.4]  # away: its move is ignored
    x = encode(obs, 10, 11, 100, 1, (), [1])
    np.testing.assert_array_equal(x[6:10], np.array([0.3, 0.4, 0.7, 0.7], np.float32))
    np.testing.assert_array_equal(encode(obs, 10, 11, 100, None, ()), encode(obs, 10, 11, 100, None, (), []))
    obs_in = Observation(t=0, aoi=np.ones(3, np.int64), prob=np.full(3, 0.5), active=None, uav_cell=cells,
                         uav_xy=(cells - 5) * 100.0, battery=np.full(2, 9), delta=np.full(2, 9),
                         away=np.array([False, False]), valid_moves=np.ones((2, 5), bool))
    assert moved_positions(obs_in, [1], 11) == [0.3, 0.5]  # in service: north is +y


def test_dqn_policy_in_simulate_makes_the_gym_envs_choices():
    """DqnPolicy._predict re-creates the env's per-UAV states (post-move positions included)."""
    import torch

    from policies.dqn.agent import DqnPolicy
    from policies.dqn.network import QNetwork

    env = UavAoIEnv(scenario="paper", predictor="fa", horizon=300)
    obs, info = env.reset(seed=5)
    d, u = env.core.n_devices, env.core.n_uavs
    torch.manual_seed(3)
    net = QNetwork(len(obs), n_actions(d))
    with torch.no_grad():
        for p in net.parameters():
            p.mul_(4.0)  # picks that depend strongly on the state
    policy = DqnPolicy(net, len(obs), "fa", "random-net")
    done, shown = False, 0
    while not done:
        q = policy.q_values(obs)
        q[info["action_mask"] == 0] = -np.inf
        if info["uav"] == 1:
            shown += int(not np.array_equal(_positions(obs, d, u), _positions(env.core.encode(None, ()), d, u)))
        obs, _, _, done, info = env.step(int(q.argmax()))
    assert shown > 0  # UAV 0 moved in some slots, and UAV 1 saw it
    ref = simulate("paper", policy, slots=300, seed=env.core.sim.world.seed, predictor="fa")
    for key in ("served", "battery", "uav_cell"):
        assert np.array_equal(env.core.sim.record.arrays[key], ref.arrays[key]), key


def test_a_stable_baselines3_model_is_a_policy(tmp_path):
    """sb3:MODEL.zip acts in simulate() as the model acts in the environment, slot for slot, and the CLI
    runs it with --predictor; a file that is not a model is a one-line error."""
    sb3 = pytest.importorskip("stable_baselines3")
    from desim_cli.main import main
    from desim_uav.errors import DesimError

    env = UavAoIEnv(scenario="paper", predictor="fa", horizon=60)
    model = sb3.DQN("MlpPolicy", env, learning_starts=50, buffer_size=1000, seed=0, verbose=0)
    model.learn(total_timesteps=300)
    from policies.sb3 import SIDECAR, save

    assert save(model, tmp_path / "model", env) == tmp_path / "model.zip"  # with its sidecar
    obs, _ = env.reset(seed=3)
    done = False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, _, done, _ = env.step(int(action))
    policy = make_policy(f"sb3:{tmp_path / 'model.zip'}")
    ref = simulate("paper", policy, slots=60, seed=env.core.sim.world.seed, predictor="fa")
    for key in ("served", "battery", "uav_cell"):
        assert np.array_equal(env.core.sim.record.arrays[key], ref.arrays[key]), key
    assert main(["simulate", "-s", "paper", "-p", f"sb3:{tmp_path / 'model.zip'}", "--predictor", "fa",
                 "-n", "50", "--json"]) == 0
    # the sidecar: its predictor is the default, another scenario is refused, without it a warning
    assert simulate("paper", f"sb3:{tmp_path / 'model.zip'}", slots=20, seed=1).meta["predictor"] == "fa"
    with pytest.raises(DesimError, match="was trained on scenario 'paper'.*model.zip.desim.json to run it anyway"):
        simulate(preset("paper").override({"uav.speed_mps": 20.0}), f"sb3:{tmp_path / 'model.zip'}", slots=20)
    assert simulate(preset("paper").override({"sim.slots": 77}), policy, slots=20, seed=1)  # the run length is free
    (tmp_path / f"model.zip{SIDECAR}").unlink()
    with pytest.warns(UserWarning, match="has no model.zip.desim.json"):
        make_policy(f"sb3:{tmp_path / 'model.zip'}")
    (tmp_path / "junk.zip").write_text("not a model")
    with pytest.raises(DesimError, match="not a saved Stable-Baselines3 model"):
        make_policy(f"sb3:{tmp_path / 'junk.zip'}")
