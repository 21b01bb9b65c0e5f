"""DQN: checkpoints (atomic, safe, resumable bit-identically after SIGKILL), policy from a run folder."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("gymnasium")

from analysis import simulate  # noqa: E402
from desim_uav.errors import DesimError  # noqa: E402
from desim_uav.scenario import preset  # noqa: E402
from desim_uav.simulation import policy_context  # noqa: E402
from desim_uav.world import build_world  # noqa: E402
from policies import make_policy  # noqa: E402
from policies.dqn import checkpoint  # noqa: E402
from policies.dqn.agent import DqnPolicy  # noqa: E402
from policies.dqn.config import DqnConfig, Update  # noqa: E402
from policies.dqn.train import TrainingDiverged, train  # noqa: E402


class Evil:
    """Unpickling an instance needs code; torch.load(weights_only=True) must refuse it."""


#: a small table1 run, its settings by path (as `train --set` names them)
TINY = {"total_timesteps": 1200, "horizon": 40, "update.learning_starts": 200, "update.buffer_size": 2000, "seed": 3}


def tiny_cfg(changes=None) -> DqnConfig:
    """TINY on table1 (the DqnConfig defaults), with ``changes`` (by path) on top."""
    return DqnConfig.from_settings("table1", {**TINY, **(changes or {})})


def weights(run_dir):
    return checkpoint.load(run_dir)["q"]


def test_save_load_gives_identical_actions(tmp_path):
    train("paper", "fa", tiny_cfg(), tmp_path / "run")
    p1, p2 = DqnPolicy.load(tmp_path / "run"), make_policy(str(tmp_path / "run"))
    for a, b in zip(p1.q.state_dict().values(), p2.q.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    r1 = simulate("paper", p1, slots=200, seed=5, predictor="fa")
    r2 = simulate("paper", p2, slots=200, seed=5, predictor="fa")
    assert np.array_equal(r1.arrays["served"], r2.arrays["served"])
    log = (tmp_path / "run" / "log.csv").read_text().splitlines()
    assert log[0].startswith("step,episode,episode_reward") and len(log) == 1 + 1200 // 80


@pytest.mark.parametrize("lr_schedule", ["constant", "linear"])
def test_resume_in_process_is_bit_identical(tmp_path, lr_schedule):
    cfg = tiny_cfg({"update.lr_schedule": lr_schedule})
    train("paper", "fa", cfg, tmp_path / "a")
    # stop mid-run after the 400-step checkpoint (steps 400..479 are lost), then resume
    train("paper", "fa", cfg, tmp_path / "b", stop_after=470)
    assert checkpoint.load(tmp_path / "b")["step"] == 400
    res = train("paper", "fa", cfg, tmp_path / "b")
    assert res.resumed_from == 400
    for (k, a), b in zip(weights(tmp_path / "a").items(), weights(tmp_path / "b").values(), strict=True):
        assert torch.equal(a, b), k
    assert (tmp_path / "a" / "log.csv").read_text().split("\n")[1].split(",")[:5] == (
        (tmp_path / "b" / "log.csv").read_text().split("\n")[1].split(",")[:5]
    )


@pytest.mark.slow
def test_sigkill_and_rerun_gives_the_uninterrupted_policy(tmp_path):
    argv = [sys.executable, "-m", "desim_cli.main", "train", "-s", "paper", "--predictor", "fa",
            "--steps", "2400", "--horizon", "40", "--seed", "2", "--no-progress"]
    subprocess.run(argv + ["--out", str(tmp_path / "whole")], check=True, capture_output=True, timeout=300)
    killed = tmp_path / "killed"
    proc = subprocess.Popen(argv + ["--out", str(killed)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while not (killed / "checkpoint.pt").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    step_at_kill = checkpoint.load(killed)["step"]
    assert 0 < step_at_kill < 2400
    r = subprocess.run(argv + ["--out", str(killed)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "resumed at step" in r.stderr, r.stderr
    for (k, a), b in zip(weights(tmp_path / "whole").items(), weights(killed).values(), strict=True):
        assert torch.equal(a, b), k


def test_damaged_and_foreign_checkpoints_are_refused(tmp_path):
    run = tmp_path / "run"
    train("paper", "fa", tiny_cfg(), run)
    good = (run / "checkpoint.pt").read_bytes()
    (run / "checkpoint.pt").write_bytes(good[: len(good) // 2])
    with pytest.raises(DesimError, match="not a readable desim-uav checkpoint"):
        train("paper", "fa", tiny_cfg(), run)
    assert len((run / "checkpoint.pt").read_bytes()) == len(good) // 2  # never overwritten
    # the policy file (weights only, what `--policy RUN_DIR` reads) is held to the same rules
    pol = (run / "policy.pt").read_bytes()
    (run / "policy.pt").write_bytes(pol[: len(pol) // 2])
    r = subprocess.run([sys.executable, "-m", "desim_cli.main", "simulate", "-s", "paper", "-p", str(run)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "truncated" in r.stderr and "Traceback" not in r.stderr
    for name in ("policy.pt", "checkpoint.pt"):
        torch.save({"format": "something-else"}, run / name)
        with pytest.raises(DesimError, match="not a desim-uav DQN checkpoint"):
            (DqnPolicy.load if name == "policy.pt" else lambda r: train("paper", "fa", tiny_cfg(), r))(run)
        torch.save({"format": checkpoint.FORMAT, "x": Evil()}, run / name)
        with pytest.raises(DesimError, match="not a readable"):
            (DqnPolicy.load if name == "policy.pt" else lambda r: train("paper", "fa", tiny_cfg(), r))(run)


def test_policy_file_holds_the_final_weights_without_the_replay_memory(tmp_path):
    run = tmp_path / "run"
    train("paper", "fa", tiny_cfg(), run)
    full, small = checkpoint.load(run), checkpoint.load(run, checkpoint.POLICY_FILENAME)
    assert "replay" not in small and "optimizer" not in small and small["finished"] and small["step"] == full["step"]
    for k, v in full["q"].items():
        assert torch.equal(v, small["q"][k]), k
    assert (run / "policy.pt").stat().st_size < (run / "checkpoint.pt").stat().st_size / 5


def test_other_settings_are_not_mixed(tmp_path):
    train("paper", "fa", tiny_cfg(), tmp_path / "run")
    with pytest.raises(DesimError, match="other settings"):
        train("paper", "fa", tiny_cfg({"seed": 4}), tmp_path / "run")
    with pytest.raises(DesimError, match="another scenario or predictor"):
        train("paper", "bayes", tiny_cfg(), tmp_path / "run")


def test_nan_reward_stops_training_and_names_the_step(tmp_path, monkeypatch):
    from desim_uav.envs.gym_env import UavAoIEnv

    real = UavAoIEnv.step
    calls = {"n": 0}

    def poisoned(self, action):
        calls["n"] += 1
        out = list(real(self, action))
        if calls["n"] == 77:
            out[1] = float("nan")
        return tuple(out)

    monkeypatch.setattr(UavAoIEnv, "step", poisoned)
    with pytest.raises(TrainingDiverged, match="step 76: the reward is nan"):
        train("paper", "fa", tiny_cfg(), tmp_path / "run")


def test_policy_refuses_another_problem_size(tmp_path):
    train("paper", "fa", tiny_cfg(), tmp_path / "run")
    p = DqnPolicy.load(tmp_path / "run")
    world = build_world(preset("dense"))
    with pytest.raises(DesimError, match="trained for a state of 40 inputs"):
        p.reset(0, policy_context(world))


@pytest.mark.slow
def test_dqn_learns_on_a_tiny_scenario(tmp_path):
    """8 000 steps of genie-DRL (the default recipe) beat random walk in reward, paired over evaluation seeds."""
    from pathlib import Path

    from analysis.confidence import t_interval
    from desim_uav.metrics import summarize

    tiny = str(Path(__file__).resolve().parents[1] / "scenarios" / "tiny.toml")
    train(tiny, "genie", DqnConfig.from_recipe("tuned", total_timesteps=8000, horizon=100, seed=0), tmp_path / "run")
    dqn = make_policy(str(tmp_path / "run"))

    def reward(policy, seed):
        return summarize(simulate(tiny, policy, slots=1000, seed=seed, predictor="genie"))["mean_reward"]

    seeds = range(100, 104)
    diff = [reward(dqn, s) - reward(make_policy("random"), s) for s in seeds]
    assert t_interval(diff, 0.99).low > 0, diff


def test_tune_grid_and_reward_function_2(tmp_path):
    from policies.dqn.tune import parse_grid, r_dqn, tune

    assert parse_grid("0,25x0,500,1000") == [(0, 0), (0, 500), (0, 1000), (25, 0), (25, 500), (25, 1000)]
    with pytest.raises(DesimError, match="--grid"):
        parse_grid("1,2,3")
    meta = {"reward": (25.0, 500.0, "nW"), "power_ref_w": 3.1e-11}
    # -A R P with P in nW: -(10 * 4 * 0.5)
    assert r_dqn({"ergodic_age": 10.0, "accumulative_regret": 4, "ergodic_power_w": 0.5e-9}, meta) == pytest.approx(-20.0)
    from pathlib import Path

    tiny = str(Path(__file__).resolve().parents[1] / "scenarios" / "tiny.toml")
    res = tune(tiny, "genie", [(0.0, 0.0), (25.0, 500.0)], tmp_path, inner_steps=600, episodes=4, eval_slots=100)
    d = res.as_dict()
    assert d["grid_choice"] == list(res.grid[int(np.argmax(res.grid_scores))])
    assert len(d["pulls"]) == 4 and len(d["outer_q"]) == 2 and (tmp_path / "tune.json").exists()
    # each grid score is eq. (reward_function_2) of its agent's own evaluation (seed 10 000), worked out here
    # from a fresh run of the cached inner agent: -A-bar * R * P-bar with the power in nW (the scenario's unit)
    from desim_uav.metrics import summarize
    from desim_uav.scenario import load_scenario

    assert load_scenario(tiny).reward.power_unit == "nW"
    for (z1, z2), score, m in zip(res.grid, res.grid_scores, res.metrics, strict=True):
        sc = load_scenario(tiny).override({"reward.zeta1": z1, "reward.zeta2": z2})
        agent = DqnPolicy.load(tmp_path / "inner" / f"z1={z1:g}_z2={z2:g}")
        s = summarize(simulate(sc, agent, slots=100, seed=10_000, predictor="genie"))
        assert (m["ergodic_age"], m["accumulative_regret"], m["ergodic_power_w"]) == (
            s["ergodic_age"], s["accumulative_regret"], s["ergodic_power_w"])
        assert s["accumulative_regret"] > 0 and s["ergodic_power_w"] > 0  # a product that is not 0 by a 0 factor
        assert score == pytest.approx(-s["ergodic_age"] * s["accumulative_regret"] * s["ergodic_power_w"] * 1e9, rel=1e-12)


def test_numpy_inference_matches_torch(tmp_path):
    train("paper", "fa", tiny_cfg(), tmp_path / "run")
    fast, ref = DqnPolicy.load(tmp_path / "run"), DqnPolicy.load(tmp_path / "run")
    ref.use_torch = True
    x = np.random.default_rng(0).random((50, fast.n_inputs)).astype(np.float32)
    with torch.no_grad():
        np.testing.assert_allclose(np.stack([fast.q_values(r) for r in x]), ref.q(torch.from_numpy(x)).numpy(), rtol=1e-4, atol=1e-4)
    # the numpy path (one float32 forward per UAV) makes the torch path's decisions
    a = simulate("paper", fast, slots=300, seed=2, predictor="fa")
    b = simulate("paper", ref, slots=300, seed=2, predictor="fa")
    for key in ("served", "uav_cell", "battery"):
        assert np.array_equal(a.arrays[key], b.arrays[key]), key
    # an untrained network's picks vary with the state: every kind of decision is compared
    from policies.dqn.network import QNetwork

    torch.manual_seed(1)
    net = QNetwork(fast.n_inputs, fast.q.net[-1].out_features)
    with torch.no_grad():
        for p in net.parameters():
            p.mul_(4.0)  # larger weights: picks that depend strongly on the state
    fast, ref = DqnPolicy(net, fast.n_inputs, "fa", "random-net"), DqnPolicy(net, fast.n_inputs, "fa", "random-net", use_torch=True)
    a = simulate("paper", fast, slots=300, seed=2, predictor="fa")
    b = simulate("paper", ref, slots=300, seed=2, predictor="fa")
    for key in ("served", "uav_cell", "battery"):
        assert np.array_equal(a.arrays[key], b.arrays[key]), key
    assert len(set(a.arrays["served"].ravel().tolist())) > 3


def test_linear_epsilon_schedule_is_part_of_the_run(tmp_path):
    import csv

    cfg = tiny_cfg({"exploration.schedule": "linear", "exploration.fraction": 0.5})
    train("paper", "fa", cfg, tmp_path / "lin")
    rows = list(csv.DictReader((tmp_path / "lin" / "log.csv").open()))
    eps = [float(r["epsilon"]) for r in rows]
    steps = [int(r["step"]) for r in rows]
    x = cfg.exploration
    half = x.fraction * cfg.total_timesteps
    for s, e in zip(steps, eps, strict=True):  # logged at episode ends: the value of the episode's last step
        assert e == pytest.approx(max(x.end, x.start - (x.start - x.end) * (s - 1) / half), abs=1e-9)
    assert eps[-1] == x.end and eps[0] < 1.0
    # other settings: refused on the same folder
    with pytest.raises(DesimError, match="other settings"):
        train("paper", "fa", tiny_cfg({"exploration.schedule": "linear", "exploration.end": 0.1}), tmp_path / "lin")
    assert tiny_cfg().digest() != tiny_cfg({"exploration.end": 0.1}).digest()


def test_linear_learning_rate_falls_to_zero_at_the_last_step(tmp_path):
    cfg = tiny_cfg({"update.lr_schedule": "linear", "update.train_frequency": 4})
    train("paper", "fa", cfg, tmp_path / "lin")
    u = cfg.update
    last = max(s for s in range(u.learning_starts, cfg.total_timesteps) if s % u.train_frequency == 0)
    lr = checkpoint.load(tmp_path / "lin")["optimizer"]["lr"]
    assert lr == pytest.approx(u.learning_rate * (1 - last / cfg.total_timesteps), rel=1e-12)
    assert 0 < lr < u.learning_rate / 100
    train("paper", "fa", tiny_cfg({"update.train_frequency": 4}), tmp_path / "const")
    assert not all(torch.equal(a, b) for a, b in zip(weights(tmp_path / "lin").values(),
                                                      weights(tmp_path / "const").values(), strict=True))
    with pytest.raises(DesimError, match="update.lr_schedule: must be one of 'constant', 'linear', got 'cosine'"):
        DqnConfig.from_settings("table1", {"update.lr_schedule": "cosine"})


def test_a_run_of_another_scenario_is_refused(tmp_path):
    run = tmp_path / "run"
    train("paper", "fa", tiny_cfg(), run)
    assert train("paper", "fa", tiny_cfg(), run).steps == TINY["total_timesteps"]  # finished: returned
    with pytest.raises(DesimError, match="another scenario"):
        train(load_paper_with({"observation.lstm_train_slots": 500}), "fa", tiny_cfg(), run)


def load_paper_with(changes):
    from desim_uav.scenario import load_scenario

    return load_scenario("paper").override(changes)


def test_discount_is_one_inside_a_slot_and_gamma_at_its_end(tmp_path):
    """Per-slot discounting: on `paper` (U = 2) the replay memory holds discount 1 for UAV 0's step (the
    slot goes on) and gamma for UAV 1's (it completes the slot, which pays the reward), the episode's
    last (truncated) step included; and the TD loss is zero exactly at the targets of a 2-UAV slot worked
    out by hand."""
    from policies.dqn.network import QNetwork
    from policies.dqn.update import td_loss

    cfg = DqnConfig(total_timesteps=80, horizon=40, seed=2, checkpoints=1,
                    update=Update(learning_starts=80, buffer_size=200, gamma=0.8, reward_scale=0.5))
    train("paper", "fa", cfg, tmp_path / "run")
    rp = checkpoint.load(tmp_path / "run")["replay"]
    d, u = 10, 2
    turn = rp["obs"][:, 2 * d + 4 * u : 2 * d + 5 * u].argmax(1)
    disc, r = rp["discounts"], rp["rewards"]
    assert torch.equal(disc, torch.where(turn == 1, 0.8, 1.0))  # 40 slots: steps 0..79, truncated at 79
    # the slot's reward on its last step: the same actions replayed on the environment (same seed) pay
    # 0 on UAV 0's step and r(t) on UAV 1's, which the memory holds times reward_scale (float32)
    from desim_uav.envs import UavAoIEnv

    env = UavAoIEnv(scenario="paper", predictor="fa", horizon=40)
    first, _ = env.reset(seed=2)
    assert np.array_equal(rp["obs"][0].numpy(), first)
    paid = np.array([env.step(a)[1] for a in rp["actions"].tolist()])
    assert np.all(paid[turn.numpy() == 0] == 0) and np.all(paid[turn.numpy() == 1] != 0)
    np.testing.assert_allclose(r.numpy(), 0.5 * paid, rtol=1e-6)
    # by hand: y_0 = 0 + 1 * max Q'(s_1), y_1 = r scaled + 0.8 * max Q'(s_2) (truncation still bootstraps)
    torch.manual_seed(0)
    net = QNetwork(rp["obs"].shape[1], rp["next_masks"].shape[1])
    idx = torch.tensor([0, 1, len(r) - 1])  # the two steps of slot 0 and the truncated last step
    with torch.no_grad():
        q_next = torch.where(rp["next_masks"][idx], net(rp["next_obs"][idx]), -1e30).amax(1)
        q_sa = net(rp["obs"][idx]).gather(1, rp["actions"][idx, None]).squeeze(1)
    y = torch.stack([q_next[0], r[1] + 0.8 * q_next[1], r[idx[2]] + 0.8 * q_next[2]])
    assert disc[idx].tolist() == pytest.approx([1.0, 0.8, 0.8])
    # with rewards shifted so that Q(s, a) is the hand-made target, the loss is 0; unshifted it is not
    batch = (rp["obs"][idx], rp["actions"][idx], r[idx], rp["next_obs"][idx], disc[idx], rp["next_masks"][idx])
    shifted = (batch[0], batch[1], batch[2] + (q_sa - y), batch[3], batch[4], batch[5])
    assert float(td_loss(net, net, batch).detach()) > 1e-6
    assert float(td_loss(net, net, shifted).detach()) == pytest.approx(0.0, abs=1e-10)
