"""The per-device Q-network option (DqnConfig.network.kind = "device"): forward passes, symmetry, runs."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("gymnasium")

from analysis import simulate  # noqa: E402
from desim_uav.errors import DesimError  # noqa: E402
from desim_uav.scenario import load_scenario  # noqa: E402
from policies.dqn import checkpoint  # noqa: E402
from policies.dqn.agent import DqnPolicy  # noqa: E402
from policies.dqn.config import DqnConfig  # noqa: E402
from policies.dqn.device_network import DeviceQNetwork  # noqa: E402
from policies.dqn.train import train  # noqa: E402

D, U = 6, 2


def _state(rng, d=D, u=U, turn=0, taken=()):
    """A valid state vector of envs/features.py: values in [0, 1], a one-hot turn, taken flags."""
    x = rng.random(3 * d + 5 * u).astype(np.float32)
    x[2 * d + 4 * u : 2 * d + 5 * u] = 0.0
    if turn is not None:
        x[2 * d + 4 * u + turn] = 1.0
    x[2 * d + 5 * u :] = 0.0
    for dev in taken:
        x[2 * d + 5 * u + dev] = 1.0
    return x


def _net(seed=0, move_features=False, decomposed=False):
    torch.manual_seed(seed)
    cells = np.random.default_rng(seed).integers(0, 11, size=(D, 2)) / 10.0
    return DeviceQNetwork(D, U, 32, cells, move_features=move_features, grid_cells=11, decomposed=decomposed)


@pytest.mark.parametrize("move_features, decomposed", [(False, False), (True, False), (False, True), (True, True)])
def test_numpy_forward_equals_the_torch_module(move_features, decomposed):
    net, rng = _net(move_features=move_features, decomposed=decomposed), np.random.default_rng(1)
    f = net.numpy_forward()
    for turn, taken in [(0, ()), (1, (2,)), (None, ())]:
        x = _state(rng, turn=turn, taken=taken)
        want = net(torch.from_numpy(x)[None])[0].detach().numpy()
        got = f(x)
        assert got.shape == (5 * (D + 1),)
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("move_features, decomposed", [(False, False), (True, True)])
def test_numpy_forward_of_a_batch_equals_the_module_and_each_state_alone(move_features, decomposed):
    """One call on 200 states whose UAVs share few cells (turns, taken devices and the global view mixed)."""
    net, rng = _net(3, move_features=move_features, decomposed=decomposed), np.random.default_rng(3)
    f = net.numpy_forward()
    xs = []
    for i in range(200):
        x = _state(rng, turn=None if i % 9 == 0 else i % U, taken=(i % D,) if i % 3 else ())
        x[2 * D : 2 * D + 2 * U] = rng.integers(0, 4, 2 * U) / 10.0
        xs.append(x)
    xs = np.stack(xs)
    want = net(torch.from_numpy(xs)).detach().numpy()
    got = f(xs)
    assert got.shape == want.shape == (200, 5 * (D + 1))
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(np.stack([f(x) for x in xs[:20]]), got[:20], rtol=1e-6, atol=1e-6)


def test_small_batches_keep_their_geometry_and_give_each_state_its_own_values():
    """A fixed policy's batches of 2-4 states (a team's UAVs) keep their geometry: called again (the batch kept),
    reordered or one state alone (its rows kept), or with other AoI and predictions on the same cells (the geometry kept, the rest
    not), every row is what a fresh forward gives that state alone."""
    net, rng = _net(5, move_features=True, decomposed=True), np.random.default_rng(5)
    f = net.numpy_forward(fixed=True)
    xs = np.stack([_state(rng, turn=t) for t in (0, 1, None)])
    xs[:, 2 * D : 2 * D + 2 * U] = xs[0, 2 * D : 2 * D + 2 * U]  # one placement of the UAVs, three turns

    def alone(x):
        return net.numpy_forward(fixed=True)(x)  # its own, empty keep

    calls = [xs, xs, xs[[2, 0, 1]], xs[:2], xs[1:2], xs[2:3]]  # then alone: a row kept from its batch
    other = xs.copy()
    other[:, : 2 * D] = rng.random((3, 2 * D))  # the same cells and turns, other AoI and predictions
    calls.append(other)
    for batch in calls:
        got = f(batch)
        for i, x in enumerate(batch):
            np.testing.assert_allclose(got[i], alone(x), rtol=1e-12, atol=1e-12)
    assert not np.allclose(f(other), f(xs))  # the kept geometry did not keep the values


@pytest.mark.parametrize("fixed", [True, False])
@pytest.mark.parametrize("move_features, u", [(True, 2), (False, 2), (True, 3), (True, 5)])
def test_a_teams_slot_reads_its_geometry_from_per_cell_tables_to_the_last_bit(fixed, move_features, u):
    """A team's U states at one placement on grid cells, UAV u's turn in row u: the per-cell tables give what
    _geometry computes, bit for bit, in the fixed policy's float64 and in training's float32, and the forward pass
    that reads them (a new placement, or a team of more than 4) gives what one without them gives, to the last bit;
    anything else (other turns, two placements, a cell off the grid, another batch size) is left to _geometry."""
    from policies.dqn.device_network import NUMPY, _Kit

    torch.manual_seed(6)
    rng = np.random.default_rng(6)
    net = DeviceQNetwork(D, u, 32, rng.integers(0, 11, size=(D, 2)) / 10.0, move_features=move_features,
                         grid_cells=11, decomposed=True)
    dtype = np.float64 if fixed else np.float32
    cells = net.device_cells.numpy().astype(dtype)
    kit = _Kit(NUMPY, None, None, None, None, cells,
               net.move_steps.numpy().astype(dtype) if move_features else None, None, None, None)
    tables = net._placement_tables(kit, dtype)
    f = net.numpy_forward(fixed=fixed)
    with pytest.MonkeyPatch.context() as mp:  # the same forward pass, computing every geometry
        mp.setattr(DeviceQNetwork, "_placement_tables", lambda self, k, d: (lambda x: None))
        computed = net.numpy_forward(fixed=fixed)
    pos = slice(2 * D, 2 * D + 2 * u)
    for trial in range(30):
        xs = np.stack([_state(rng, u=u, turn=t) for t in range(u)])
        xs[:, pos] = (rng.integers(0, 11, 2 * u) / 10.0).astype(np.float32)  # one placement
        if trial % 5 == 0:
            xs[:, 2 * D : 2 * D + 2] = xs[:, 2 * D + 2 : 2 * D + 4]  # two UAVs on one cell
        x = xs.astype(dtype)
        got, want = tables(x), net._geometry(x, kit)
        assert got is not None
        for a, b in zip(got, want, strict=True):
            assert (a is None and b is None) or (a.dtype == b.dtype and np.array_equal(a, b))
        assert np.array_equal(f(xs), computed(xs))
    off, beyond = x.copy(), x.copy()
    off[:, 2 * D] += 0.01  # UAV 0 between cells
    beyond[:, pos] = 1.5  # past the grid's last cell
    swapped, split = x[[1, 0, *range(2, u)]], x.copy()
    split[1, 2 * D] = split[0, 2 * D] + 0.1  # row 1 sees another placement
    assert all(tables(bad) is None for bad in (off, beyond, swapped, split, x[:1]))


def test_move_distances_by_hand():
    """UAV 1 at cell (3, 4) decides; device 0 at (5, 4): after 'east' (+1, 0) it is 1 cell away."""
    net = DeviceQNetwork(2, 2, 8, np.array([[0.5, 0.4], [0.3, 0.0]]), move_features=True, grid_cells=11)
    x = np.zeros(3 * 2 + 5 * 2, dtype=np.float32)
    x[4:8] = [0.9, 0.9, 0.3, 0.4]  # UAV 0 at (9, 9), UAV 1 at (3, 4)
    x[4 + 4 * 2 + 1] = 1.0  # UAV 1's turn
    g = net.move_distances(torch.from_numpy(x)[None])[0].numpy().transpose(1, 2, 0) * np.array([10.0, 100.0])  # (D, 5, 2)
    # moves: hover, north (0, +1), south (0, -1), east (+1, 0), west (-1, 0)
    np.testing.assert_allclose(g[0, :, 0], [2, 3, 3, 1, 3], atol=1e-4)  # Manhattan, in cells
    np.testing.assert_allclose(g[0, :, 1], [4, 5, 5, 1, 9], atol=1e-4)  # squared Euclidean, in cells^2
    np.testing.assert_allclose(g[1, :, 0], [4, 5, 3, 5, 5], atol=1e-4)  # device 1 at (3, 0)
    np.testing.assert_allclose(g[1, :, 1], [16, 25, 9, 17, 17], atol=1e-4)


def test_move_term_changes_only_the_device_rows_and_each_by_its_pair():
    net, rng = _net(4, move_features=True), np.random.default_rng(4)
    x = _state(rng)
    xt = torch.from_numpy(x)[None]
    with torch.no_grad():
        before = net(xt)[0].reshape(D + 1, 5).clone()
        net.move_coef.bias.add_(torch.tensor([0.0, 1.0]))  # + 1 x the squared distance of each pair
        after = net(xt)[0].reshape(D + 1, 5)
        g = net.move_distances(xt)[0][1]  # L2 (D, 5)
    torch.testing.assert_close(after[0], before[0])  # 'nobody' has no device, so no pair term
    torch.testing.assert_close(after[1:] - before[1:], g, atol=1e-5, rtol=1e-5)
    assert g.std() > 0.01  # the pairs differ, so the check has teeth


def test_numpy_forward_follows_in_place_updates():
    net, rng = _net(), np.random.default_rng(2)
    f, x = net.numpy_forward(), _state(rng)
    before = f(x).copy()
    with torch.no_grad():
        net.head[-1].bias.add_(1.0)
    np.testing.assert_allclose(f(x), before + 1.0, rtol=1e-5, atol=1e-5)  # 'nobody' too: one shared head
    with torch.no_grad():  # the encoder's cell columns (a constant input) are followed as well
        net.enc.weight[:, 10:12].add_(0.5)
    want = net(torch.from_numpy(x)[None])[0].detach().numpy()
    np.testing.assert_allclose(f(x), want, rtol=1e-5, atol=1e-5)


def test_nobody_is_the_shared_head_on_a_zero_feature_device():
    """Q(s, nobody) = head(ReLU(enc(phi_0) + ctx(s))), phi_0 = 0 but the deciding UAV's Delta and away flag."""
    net, rng = _net(4), np.random.default_rng(4)
    assert not hasattr(net, "none")  # no separate head
    x = _state(rng, turn=1, taken=(0,))
    s = torch.from_numpy(x)[None]
    phi0 = torch.zeros(1, 12)
    d, u = D, U
    phi0[0, 8] = float(x[2 * d + 2 * u + 1])  # UAV 1's Delta
    phi0[0, 9] = float(x[2 * d + 3 * u + 1])  # and away flag
    e0 = torch.relu(net.enc(phi0) + net.ctx(s))
    torch.testing.assert_close(net(s)[0, :5], net.head(e0)[0])
    # and the numpy acting path agrees
    np.testing.assert_allclose(net.numpy_forward()(x)[:5], net(s)[0, :5].detach().numpy(), rtol=1e-5, atol=1e-5)


def test_relabelling_devices_permutes_their_q_rows():
    """One shared scorer: swap two devices' state entries *and* cells, and their Q rows swap.

    (The context MLP sees the state vector in device order, so this holds only for an
    equal context; the test zeroes its first layer's weights on the permuted entries.)
    """
    net, rng = _net(3), np.random.default_rng(3)
    perm = np.array([1, 0, 2, 3, 4, 5])
    with torch.no_grad():
        w = net.ctx[0].weight
        for block in (0, D, 2 * D + 5 * U):  # aoi, prob, taken blocks
            w[:, block : block + 2] = 0.0
    x = _state(rng, taken=(1,))
    y = x.copy()
    for block in (0, D, 2 * D + 5 * U):
        y[block : block + D] = x[block : block + D][perm]
    swapped = DeviceQNetwork(D, U, 32, net.device_cells.numpy()[perm])
    swapped.load_state_dict({**net.state_dict(), "device_cells": net.device_cells[perm]})
    qx = net(torch.from_numpy(x)[None])[0].reshape(D + 1, 5)
    qy = swapped(torch.from_numpy(y)[None])[0].reshape(D + 1, 5)
    torch.testing.assert_close(qy[1:], qx[1:][perm])
    torch.testing.assert_close(qy[0], qx[0])
    assert not torch.allclose(qx[1], qx[2])  # the rows differ, so the check has teeth


#: a small run of the per-device network on table1, its settings by path (as `train --set` names them)
TINY = {"total_timesteps": 1200, "horizon": 40, "update.learning_starts": 200, "update.buffer_size": 2000, "seed": 3,
        "network.kind": "device", "network.width": 16}


def tiny_cfg(changes=None) -> DqnConfig:
    """TINY on table1, with ``changes`` (by path) on top."""
    return DqnConfig.from_settings("table1", {**TINY, **(changes or {})})


@pytest.mark.parametrize("move_features, decompose", [(False, False), (True, False), (False, True)])
def test_device_run_saves_loads_and_resumes_bit_identically(tmp_path, move_features, decompose):
    cfg = tiny_cfg({"network.move_features": move_features, "network.decompose": decompose})
    train("scenarios/tiny.toml", "genie", cfg, tmp_path / "a")
    train("scenarios/tiny.toml", "genie", cfg, tmp_path / "b", stop_after=470)
    assert checkpoint.load(tmp_path / "b")["step"] == 360  # the last episode end past a tenth of the run
    assert train("scenarios/tiny.toml", "genie", cfg, tmp_path / "b").resumed_from == 360
    wa, wb = checkpoint.load(tmp_path / "a")["q"], checkpoint.load(tmp_path / "b")["q"]
    assert "device_cells" in wa
    assert ("move_steps" in wa) == move_features
    for k in wa:
        assert torch.equal(wa[k], wb[k]), k
    policy = DqnPolicy.load(tmp_path / "a")
    assert isinstance(policy.q, DeviceQNetwork)
    torch_policy = DqnPolicy(policy.q, policy.n_inputs, "genie", "a", use_torch=True)
    r1 = simulate("scenarios/tiny.toml", policy, slots=150, seed=5, predictor="genie")
    r2 = simulate("scenarios/tiny.toml", torch_policy, slots=150, seed=5, predictor="genie")
    assert np.array_equal(r1.arrays["served"], r2.arrays["served"])
    assert np.array_equal(r1.arrays["uav_cell"], r2.arrays["uav_cell"])


def test_device_network_needs_a_fixed_layout(tmp_path):
    sc = load_scenario("scenarios/tiny.toml").override({"sim.fixed_world": False})
    with pytest.raises(DesimError, match="fixed_world"):
        train(sc, "genie", tiny_cfg(), tmp_path / "c")
    with pytest.raises(DesimError, match="network.kind: must be one of 'mlp', 'device', got 'cnn'"):
        DqnConfig.from_settings("table1", {"network.kind": "cnn"})
    with pytest.raises(DesimError, match="network.move_features: not a setting of network kind 'mlp'"):
        DqnConfig.from_settings("table1", {"network.move_features": True})  # the MLP has no device rows


def test_train_recipe_sets_the_tuned_settings_and_flags_override_them(tmp_path):
    import json

    from desim_cli.main import main

    out = tmp_path / "r"
    assert main(["train", "-s", "scenarios/tiny.toml", "--predictor", "genie", "--steps", "300", "--recipe", "tuned",
                 "--horizon", "50", "--set", "update.learning_starts=100", "--no-progress", "--out", str(out)]) == 0
    cfg = json.loads((out / "config.json").read_text())
    net, x, u = cfg["network"], cfg["exploration"], cfg["update"]
    assert (net["kind"], x["schedule"], net["decompose"], net["move_features"]) == ("device", "linear", True, True)
    assert (u["lr_schedule"], u["learning_rate"]) == ("linear", 2.4e-3)
    assert (u["reward_scale"], u["gamma"], u["train_frequency"], u["batch_size"]) == (0.01, 0.9, 8, 128)
    assert (x["fraction"], cfg["horizon"], u["learning_starts"], cfg["eval"]["every"]) == (0.3, 50, 100, 5000)
    plain = tmp_path / "p"  # no --recipe: tuned
    assert main(["train", "-s", "scenarios/tiny.toml", "--steps", "200", "--no-progress", "--out", str(plain),
                 "--set", "update.learning_starts=100", "--reward-scale", "0.1"]) == 0
    cfg = json.loads((plain / "config.json").read_text())
    assert (cfg["network"]["kind"], cfg["update"]["gamma"], cfg["horizon"], cfg["update"]["reward_scale"]) == (
        "device", 0.9, 200, 0.1)
    paper = tmp_path / "t"  # --recipe table1: the paper's Table I, the DqnConfig defaults
    assert main(["train", "-s", "scenarios/tiny.toml", "--steps", "200", "--recipe", "table1", "--no-progress",
                 "--out", str(paper), "--set", "update.learning_starts=100"]) == 0
    cfg = json.loads((paper / "config.json").read_text())
    want = DqnConfig.from_settings("table1", {"total_timesteps": 200, "update.learning_starts": 100}).to_dict()
    assert {k: v for k, v in cfg.items() if k != "predictor"} == want
    assert main(["train", "-s", "scenarios/tiny.toml", "--recipe", "fast", "--out", str(tmp_path / "x")]) == 2
    with pytest.raises(DesimError, match="recipe"):
        DqnConfig.from_recipe("fast")


def test_device_policy_refuses_another_layout(tmp_path):
    train("scenarios/tiny.toml", "genie", tiny_cfg(), tmp_path / "a")
    moved = load_scenario("scenarios/tiny.toml").override({"devices.positions": [[-200.0, -200.0], [200.0, 0.0], [0.0, -200.0]]})
    with pytest.raises(DesimError, match="other device positions"):
        simulate(moved, DqnPolicy.load(tmp_path / "a"), slots=10, seed=1, predictor="genie")


def test_device_policy_refuses_another_problem_of_the_same_input_size(tmp_path):
    """D = 10, U = 2 and D = 5, U = 5 both have 3D + 5U = 40 inputs: the layout check still refuses it."""
    from desim_uav.observation import PolicyContext

    net = DeviceQNetwork(10, 2, 8, np.zeros((10, 2)))
    policy = DqnPolicy(net, 40, "genie", "x")
    sc = load_scenario("paper").override({"uav.count": 5, "devices.count": 5})
    ctx = PolicyContext(n_devices=5, n_uavs=5, cells=11, spacing_m=100.0, a_max=sc.aoi.a_max,
                        device_xy=np.zeros((5, 2)), device_cell=np.zeros((5, 2)), depots=np.zeros((4, 2)), scenario=sc)
    with pytest.raises(DesimError, match="other device positions"):
        policy.reset(seed=0, context=ctx)


def test_dqfd_recipe_is_tuned_plus_demonstrations_and_short_runs_are_told_why(tmp_path, capsys):
    import json

    from desim_cli.main import main

    short = ["train", "-s", "scenarios/tiny.toml", "--predictor", "genie", "--steps", "1000", "--recipe", "dqfd",
             "--no-progress", "--horizon", "50", "--set", "update.learning_starts=100", "--set", "eval.slots=100"]
    assert main(short + ["--out", str(tmp_path / "x")]) == 2  # 20k demonstration steps do not fit in 1 000
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "demo.steps" in err[0]
    out = tmp_path / "d"
    assert main(short + ["--set", "demo.steps=300", "--out", str(out)]) == 0
    cfg = json.loads((out / "config.json").read_text())
    demo = cfg["demo"]
    assert (cfg["network"]["kind"], cfg["update"]["gamma"], demo["policy"], demo["steps"], demo["margin"]) == (
        "device", 0.9, "greedy", 300, 0.1)
    assert cfg["network"]["move_features"] and cfg["update"]["shaping"] == 10.0
    assert cfg["eval"]["every"] == 5_000 and cfg["exploration"]["start"] == 0.05
    assert (out / "best.pt").exists()  # the final held-out evaluation of a run shorter than eval.every


# -- reward decomposition (DqnConfig.network.decompose) ------------------------------------------------------

def test_decomposed_parts_sum_to_q_and_follow_the_served_device():
    net, rng = _net(decomposed=True), np.random.default_rng(2)
    s = torch.from_numpy(np.stack([_state(rng, turn=t % U) for t in range(8)]))
    a = torch.tensor([0, 4, 5, 9, 12, 5 * D, 5 * D + 4, 17])
    q = net(s)
    parts = net.parts(s, a)
    assert parts.shape == (8, D + 1)
    torch.testing.assert_close(parts.sum(1), q.gather(1, a[:, None])[:, 0], rtol=1e-5, atol=1e-5)
    # a device's part depends only on whether a serves it (and the move): two actions that serve other
    # devices with the same move give it the same part; serving it changes only its own part and the regret part
    rows = net.rows(s)
    m = 2
    other1, other2, mine = 5 * (1 + 1) + m, 5 * (1 + 3) + m, 5 * (1 + 0) + m  # serve device 1, device 3, device 0
    p1, p2, p0 = (net.parts(s, torch.full((8,), x)) for x in (other1, other2, mine))
    torch.testing.assert_close(p1[:, 0], p2[:, 0])
    torch.testing.assert_close(p0[:, 0], rows[:, 1, m])  # serve_0(m)
    torch.testing.assert_close(p1[:, 0], rows[:, 1, 5 + m])  # skip_0(m)
    torch.testing.assert_close(p0[:, 2:D], p1[:, 2:D])  # devices 2.. are skipped by both
    torch.testing.assert_close(p0[:, D], rows[:, 1, 10 + m])  # the regret part: glob of the served row


def test_env_reward_parts_sum_to_the_reward(tmp_path):
    from desim_uav.envs import UavAoIEnv

    env = UavAoIEnv(scenario="paper", predictor="fa", horizon=60, reward_parts=True)
    D = env.core.n_devices
    r = env.core.scenario.reward
    assert (r.zeta1, r.zeta2, r.power_unit, r.regret_per_device) == (25.0, 500.0, "nW", True)
    obs, info = env.reset(seed=3)
    rng = np.random.default_rng(0)
    slots = seen_regret = seen_split = 0
    for _ in range(120):
        valid = np.flatnonzero(info["action_mask"])
        obs, reward, _, truncated, info = env.step(int(valid[rng.integers(len(valid))]))
        if "mean_aoi" in info:
            slots += 1
            parts = info["reward_parts"]
            assert parts.shape == (env.core.n_devices + 1,)
            assert parts.sum() == pytest.approx(reward, rel=1e-9, abs=1e-9)
            # R(t)'s weighted share sits with the scheduled silent devices and the idle UAVs (docs/MODEL.md#reward-decomposition)
            aoi, delivered, powers, taken, resources = env.core.sim.last_slot_devices()
            regret = info["regret"]
            omega = resources - len(delivered)
            silent = [x for x in taken if x not in delivered]
            own = parts[:-1] + np.asarray(aoi) / D
            own[delivered] += 25.0 * np.asarray(powers) * 1e9 / D  # zeta1 P_d in nW, per device
            w = 500.0 / D
            expect = np.zeros(D)
            if regret:
                expect[silent] = -w * regret / omega
            np.testing.assert_allclose(own, expect, atol=1e-9)
            assert parts[-1] == pytest.approx(-w * regret * (omega - len(silent)) / omega if regret else 0.0)
            seen_regret += regret
            seen_split += bool(regret and silent)
        else:
            assert "reward_parts" not in info
        if truncated:
            break
    assert slots == 60
    assert seen_regret and seen_split  # random actions waste resources: the split above was exercised


def _transitions(rng, b: int):
    """b random (s, a, s', mask(s')) for the TD-loss checks: s for UAV 0, s' for UAV 1."""
    s = torch.from_numpy(np.stack([_state(rng) for _ in range(b)]))
    s2 = torch.from_numpy(np.stack([_state(rng, turn=1) for _ in range(b)]))
    a = torch.from_numpy(rng.integers(0, 5 * (D + 1), b))
    m2 = torch.from_numpy(rng.random((b, 5 * (D + 1))) < 0.7)
    return s, a, s2, m2


@pytest.mark.parametrize("same_world", [False, True])
def test_decomposed_targets_sum_to_the_plain_target(same_world):
    """Also with the target network on the estimate network's world, where the device features of s and s'
    come from one call (update._rows): the loss must be the same number as the by-hand one below."""
    from policies.dqn.update import td_loss_decomposed

    q, tgt = _net(0, decomposed=True, move_features=same_world), _net(1, decomposed=True, move_features=same_world)
    if same_world:
        tgt.device_cells.copy_(q.device_cells)
    assert q.same_inputs(tgt) == same_world
    rng = np.random.default_rng(4)
    b = 16
    s, a, s2, m2 = _transitions(rng, b)
    disc = torch.full((b,), 0.9)
    parts_r = torch.from_numpy(rng.normal(size=(b, D + 1)).astype(np.float32))
    batch = (s, a, parts_r.sum(1), s2, disc, m2, parts_r)
    loss = td_loss_decomposed(q, tgt, batch)
    # by hand: a* from the target's whole Q, then the parts' targets
    with torch.no_grad():
        pick = torch.where(m2, tgt(s2), -torch.inf).argmax(1)
        y = parts_r + 0.9 * tgt.parts(s2, pick)
        torch.testing.assert_close(y.sum(1), parts_r.sum(1) + 0.9 * tgt(s2).gather(1, pick[:, None])[:, 0],
                                   rtol=1e-5, atol=1e-5)
        want = ((q.parts(s, a) - y) ** 2).sum(1).mean()
    torch.testing.assert_close(loss.detach(), want)


def test_decompose_settings_are_checked():
    with pytest.raises(DesimError, match="network.decompose: not a setting of network kind 'mlp'"):
        DqnConfig.from_settings("table1", {"network.decompose": True})
    with pytest.raises(DesimError, match="network.decompose: must be true or false"):
        DqnConfig.from_settings("table1", {"network.kind": "device", "network.decompose": "yes"})


def test_plain_td_loss_of_the_device_network_equals_the_formula():
    """td_loss on the per-device network (features of s and s' from one call) against y = r + δ max Q(s', ·)."""
    from policies.dqn.layers import masked_max
    from policies.dqn.update import td_loss

    q, tgt = _net(0, move_features=True), _net(1, move_features=True)
    tgt.device_cells.copy_(q.device_cells)
    rng = np.random.default_rng(5)
    b = 16
    s, a, s2, m2 = _transitions(rng, b)
    r = torch.from_numpy(rng.normal(size=b).astype(np.float32))
    disc = torch.full((b,), 0.9)
    loss = td_loss(q, tgt, (s, a, r, s2, disc, m2))
    with torch.no_grad():
        y = r + disc * masked_max(tgt(s2), m2)
        want = ((q(s).gather(1, a[:, None])[:, 0] - y) ** 2).mean()
    torch.testing.assert_close(loss.detach(), want)
