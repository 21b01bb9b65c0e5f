"""Learner options: potential-based shaping (DqnConfig.update.shaping), held-out selection (DqnConfig.eval)
and demonstrations (DqnConfig.demo)."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from desim_uav.errors import DesimError  # noqa: E402
from policies.dqn.config import DqnConfig, HeldOut  # noqa: E402
from policies.dqn.replay import ReplayBuffer  # noqa: E402


def table1(settings: dict) -> DqnConfig:
    """Table I with ``settings`` by path, as `train --set` and a sweep's [train] table give them."""
    return DqnConfig.from_settings("table1", settings)


def test_potential_shaping_by_hand():
    from desim_uav.envs.features import StateLayout
    from policies.dqn.shaping import Shaping

    sh = Shaping(coef=10.0, layout=StateLayout(2, 1), a_max=50)
    s = np.array([10 / 50, 30 / 50, 0.7, 0.1], np.float32)  # ages 10 and 30, then other features
    s2 = np.array([11 / 50, 1 / 50, 0.7, 0.1], np.float32)  # the second device served: ages 11 and 1
    # Phi(s) = -10 * 20 = -200, Phi(s') = -10 * 6 = -60: F = 0.9 * -60 + 200 = 146 (discount 0.9)
    assert sh(-6.0, s, s2, 0.9) == pytest.approx(-6.0 + 146.0, rel=1e-5)
    assert sh(0.0, s, s, 1.0) == 0.0  # inside a slot (discount 1, same ages): no shaping
    # split per device (reward decomposition): F_d = -c A_max / D (0.9 x_d(s') - x_d(s)), c A_max / D = 250
    np.testing.assert_allclose(sh.device_terms(s, s2, 0.9), [-250 * (0.9 * 11 / 50 - 10 / 50),
                                                             -250 * (0.9 * 1 / 50 - 30 / 50)], rtol=1e-5)
    assert sh.device_terms(s, s2, 0.9).sum() == pytest.approx(146.0, rel=1e-5)
    with pytest.raises(DesimError, match="update.shaping: must be >= 0"):
        table1({"update.shaping": -1.0})


def test_shaping_changes_the_learner_rewards_only(tmp_path):
    """Same seed: the first (all-random, epsilon = 1) episode logs the same rewards, and the replay
    memory's rewards differ by exactly discount Phi(s') - Phi(s), with each transition's own discount."""
    from policies.dqn import checkpoint
    from policies.dqn.shaping import Shaping
    from policies.dqn.train import train

    base = {"total_timesteps": 80, "horizon": 40, "update.learning_starts": 80, "update.buffer_size": 200, "seed": 2,
            "checkpoints": 1}
    train("paper", "fa", table1(base), tmp_path / "plain")
    train("paper", "fa", table1({**base, "update.shaping": 5.0}), tmp_path / "shaped")
    row = lambda run: (tmp_path / run / "log.csv").read_text().splitlines()[1].split(",")[:4]  # noqa: E731
    assert row("plain") == row("shaped")
    a, b = checkpoint.load(tmp_path / "plain")["replay"], checkpoint.load(tmp_path / "shaped")["replay"]
    assert torch.equal(a["obs"], b["obs"]) and torch.equal(a["actions"], b["actions"])
    from desim_uav.scenario import load_scenario

    sc = load_scenario("paper")
    from desim_uav.envs.features import StateLayout

    sh = Shaping(5.0, StateLayout(sc.devices.count, sc.uav.count), sc.aoi.a_max)
    want = [sh(float(r), s.numpy(), s2.numpy(), float(g))
            for r, s, s2, g in zip(a["rewards"], a["obs"], a["next_obs"], a["discounts"], strict=True)]
    np.testing.assert_allclose(b["rewards"].numpy(), want, rtol=1e-4, atol=1e-3)
    assert not torch.allclose(a["rewards"], b["rewards"])


# -- the demonstrator adapter (policies/dqn/demo.py) ----------------------------------------------

def test_demonstrator_steps_reproduce_greedys_run_through_the_adapter():
    """Every step taken from the demonstrator (unmasked) gives exactly simulate()'s greedy record (paper, U = 2)."""
    pytest.importorskip("gymnasium")
    from analysis import simulate
    from desim_uav.envs import UavAoIEnv
    from policies.dqn.demo import Demonstrator
    from policies.registry import make_policy

    env = UavAoIEnv(scenario="paper", predictor="genie", horizon=300)
    obs, info = env.reset(seed=4)
    guide, masked, done = Demonstrator("greedy", env.view), 0, False
    while not done:
        a = guide.action(info["uav"], info["action_mask"])
        if a is None:  # never for greedy's own plan: it schedules distinct devices and hovers when away
            masked += 1
            a = int(np.flatnonzero(info["action_mask"])[0])
        obs, r, term, done, info = env.step(a)
    assert masked == 0
    ref = simulate("paper", make_policy("greedy"), slots=300, seed=env.core.sim.world.seed, predictor="genie")
    for key in ("served", "uav_cell", "aoi_sum", "power_sum_w"):
        assert np.array_equal(env.core.sim.record.arrays[key], ref.arrays[key]), key
    assert ref.arrays["served"].max() >= 0  # greedy-genie served someone: the comparison has teeth


def test_demonstrator_returns_none_for_a_masked_action():
    pytest.importorskip("gymnasium")
    from desim_uav.envs import UavAoIEnv
    from policies.dqn.demo import Demonstrator

    env = UavAoIEnv(scenario="paper", predictor="genie", horizon=50)
    _, info = env.reset(seed=1)
    guide = Demonstrator("greedy", env.view)
    a = guide.action(0, info["action_mask"])
    assert a is not None
    assert guide.action(0, np.zeros_like(info["action_mask"])) is None


def test_removed_options_are_unknown_and_shaping_settings_are_checked():
    for gone in ("credit", "n_step", "guide", "guide_fraction", "shaping_position", "shaping_target", "double_q",
                 "loss"):
        with pytest.raises(DesimError, match=f"^{gone}: not a DQN setting"):
            DqnConfig.from_dict({gone: 1})
        with pytest.raises(DesimError, match=f"^update.{gone}: not a setting of update"):
            DqnConfig.from_dict({"update": {gone: 1}})
    with pytest.raises(DesimError, match="update.shaping: expected a number"):
        table1({"update.shaping": "abc"})  # as `--set update.shaping=abc` gives it
    # the flat names of the one-level settings are not unknown: each names its new place
    with pytest.raises(DesimError, match=r"^learning_rate: now update\.learning_rate; write --set update\.learning_rate=VALUE"):
        table1({"learning_rate": 1e-3})
    with pytest.raises(DesimError, match=r"^eval_every: now eval\.every; write --set eval\.every=VALUE"):
        DqnConfig.from_dict({"eval_every": 300})


# -- held-out evaluation and best weights (DqnConfig.eval, policies/dqn/selection.py) -----------------

EVAL = {"total_timesteps": 1200, "horizon": 40, "update.learning_starts": 200, "update.buffer_size": 2000, "seed": 5,
        "eval.every": 300, "eval.episodes": 1, "eval.slots": 100}


def test_eval_runs_keep_the_best_weights_and_act_with_them(tmp_path):
    import csv

    from analysis import simulate
    from desim_uav.metrics import summarize
    from policies.dqn import checkpoint
    from policies.dqn.agent import DqnPolicy
    from policies.dqn.selection import EVAL_SEED
    from policies.dqn.train import train

    train("scenarios/tiny.toml", "genie", table1(EVAL), tmp_path / "a")
    rows = list(csv.DictReader((tmp_path / "a" / "eval.csv").open()))
    steps = [int(r["step"]) for r in rows]
    assert steps == [320, 600, 920, 1200]  # the first episode end (40 steps each) past each 300, and the end
    scores = [float(r["score"]) for r in rows]
    best = max(range(len(rows)), key=scores.__getitem__)
    assert [r["best"] for r in rows].count("1") == 1 and rows[best]["best"] == "1"
    ck = checkpoint.load(tmp_path / "a", "best.pt")
    assert ck["best_step"] == steps[best] and ck["best_score"] == scores[best]
    # the run acts with best.pt, and re-simulating its held-out seed reproduces the recorded score
    policy = DqnPolicy.load(tmp_path / "a")
    rec = simulate("scenarios/tiny.toml", policy, 100, seed=EVAL_SEED, predictor="genie")
    assert summarize(rec)["mean_reward"] == pytest.approx(scores[best], rel=1e-12)
    last = DqnPolicy.load(tmp_path / "a", weights="last")
    pairs = zip(policy.q.state_dict().values(), last.q.state_dict().values(), strict=True)
    differs = any(not torch.equal(a, b) for a, b in pairs)
    assert differs == (steps[best] != 1200)


def test_evaluations_leave_training_untouched(tmp_path):
    from policies.dqn import checkpoint
    from policies.dqn.train import train

    train("scenarios/tiny.toml", "genie", table1(EVAL), tmp_path / "e")
    plain = {k: v for k, v in EVAL.items() if not k.startswith("eval.")}
    train("scenarios/tiny.toml", "genie", table1(plain), tmp_path / "p")
    we, wp = checkpoint.load(tmp_path / "e"), checkpoint.load(tmp_path / "p")
    for k in we["q"]:
        assert torch.equal(we["q"][k], wp["q"][k]), k
    assert torch.equal(we["replay"]["actions"], wp["replay"]["actions"])


def test_eval_runs_resume_bit_identically(tmp_path):
    import csv

    from policies.dqn import checkpoint
    from policies.dqn.train import train

    train("scenarios/tiny.toml", "genie", table1(EVAL), tmp_path / "a")
    # killed after an evaluation (920) that came after its last checkpoint (840)
    train("scenarios/tiny.toml", "genie", table1(EVAL), tmp_path / "b", stop_after=950)
    assert checkpoint.load(tmp_path / "b")["step"] == 840
    train("scenarios/tiny.toml", "genie", table1(EVAL), tmp_path / "b", stop_after=1)  # resume, one step
    rows = list(csv.DictReader((tmp_path / "b" / "eval.csv").open()))
    assert max(int(r["step"]) for r in rows) <= 840  # back to what the checkpoint knew...
    best_row = [int(r["step"]) for r in rows if r["best"] == "1"]
    assert best_row == [checkpoint.load(tmp_path / "b", "best.pt")["best_step"]]  # ...and best.pt agrees
    assert train("scenarios/tiny.toml", "genie", table1(EVAL), tmp_path / "b").resumed_from > 0
    for name in ("checkpoint.pt", "best.pt"):
        wa, wb = checkpoint.load(tmp_path / "a", name)["q"], checkpoint.load(tmp_path / "b", name)["q"]
        for k in wa:
            assert torch.equal(wa[k], wb[k]), (name, k)
    assert (tmp_path / "a" / "eval.csv").read_text() == (tmp_path / "b" / "eval.csv").read_text()


def test_best_weights_are_asked_for_clearly(tmp_path):
    from policies.dqn.agent import DqnPolicy
    from policies.dqn.train import train

    plain = {k: v for k, v in EVAL.items() if not k.startswith("eval.")}
    train("scenarios/tiny.toml", "genie", table1({**plain, "total_timesteps": 300}), tmp_path / "p")
    assert not (tmp_path / "p" / "best.pt").exists()
    DqnPolicy.load(tmp_path / "p")  # no held-out evaluations: the last weights
    with pytest.raises(DesimError, match=r"held-out selection \(--set eval\.every=N\)"):
        DqnPolicy.load(tmp_path / "p", weights="best")
    with pytest.raises(DesimError, match="weights"):
        DqnPolicy.load(tmp_path / "p", weights="newest")
    with pytest.raises(DesimError, match="eval.every: must be >= 1, got -1"):
        table1({"eval.every": -1})
    # a field of the switched-off group beside its switch is a contradiction; alone it switches the group on
    with pytest.raises(DesimError, match=r"^eval: switched off \(none\) and given eval\.slots; keep one$"):
        table1({"eval": None, "eval.slots": 500})
    assert table1({}).eval is None and table1({"eval.slots": 500}).eval == HeldOut(slots=500)
    # a fresh run in a folder an abandoned run left a best.pt in: the stale weights are removed
    (tmp_path / "q").mkdir()
    (tmp_path / "q" / "best.pt").write_bytes(b"stale")
    train("scenarios/tiny.toml", "genie", table1({**plain, "total_timesteps": 300}), tmp_path / "q")
    assert not (tmp_path / "q" / "best.pt").exists()
    DqnPolicy.load(tmp_path / "q")


# -- demonstrations (DqnConfig.demo, policies/dqn/demo.py) ---------------------------------------------

def test_margin_loss_by_hand():
    from policies.dqn.demo import margin_loss

    q = torch.tensor([[1.0, 2.0, 0.5], [3.0, 2.0, 0.5], [0.0, 9.0, 0.0]], requires_grad=True)
    expert = torch.tensor([0, 0, -1])
    # row 0: max(1, 2.8, 1.3) - 1 = 1.8; row 1: the expert leads by more than the margin, 0; row 2: no expert
    loss = margin_loss(q, expert, 0.8)
    assert float(loss.detach()) == pytest.approx(1.8 / 3)
    loss.backward()
    want = torch.zeros_like(q)
    want[0, 1], want[0, 0] = 1 / 3, -1 / 3  # up on the offending action, down on the expert's
    assert torch.equal(q.grad, want)


def test_replay_keeps_its_first_transitions_and_their_experts():
    mem = ReplayBuffer(5, 1, 2, keep=2)
    for i in range(9):
        mem.add([i], i % 2, float(i), [i + 1], False, [True, True], expert=i if i < 2 else -1)
    assert mem.obs[:, 0].tolist() == [0, 1, 8, 6, 7]  # 0 and 1 kept; 2..8 ring over positions 2..4
    assert mem.experts.tolist() == [0, 1, -1, -1, -1]
    batch = mem.sample(32, np.random.default_rng(0))
    assert len(batch) == 7 and set(batch[6].tolist()) <= {-1, 0, 1}
    copy = ReplayBuffer(5, 1, 2, keep=2)
    copy.load_state_dict(mem.state_dict())
    assert torch.equal(copy.experts, mem.experts) and torch.equal(copy.obs, mem.obs) and copy.pos == mem.pos
    plain = ReplayBuffer(5, 1, 2)
    plain.add([0], 0, 0.0, [1], False, [True, True])
    assert len(plain.sample(4, np.random.default_rng(0))) == 6 and not hasattr(plain, "experts")  # no keep: as before
    with pytest.raises(ValueError, match="keep"):
        ReplayBuffer(5, 1, 2, keep=5)


DEMO = {"total_timesteps": 1500, "horizon": 40, "update.learning_starts": 200, "update.buffer_size": 1000, "seed": 3,
        "demo.policy": "greedy", "demo.steps": 400}


def test_demonstrations_are_greedys_actions_and_stay_in_memory(tmp_path):
    """The first demo.steps transitions are the demonstrator's (replayed through the adapter they give greedy's
    own actions), they survive the ring's wrap-around, and nothing after them carries an expert action."""
    pytest.importorskip("gymnasium")
    from desim_uav.envs import UavAoIEnv
    from policies.dqn import checkpoint
    from policies.dqn.demo import Demonstrator
    from policies.dqn.train import train

    train("scenarios/tiny.toml", "genie", table1(DEMO), tmp_path / "d")
    replay = checkpoint.load(tmp_path / "d")["replay"]
    experts, actions = replay["experts"].numpy(), replay["actions"].numpy()
    assert replay["size"] == 1000  # 1500 steps into 1000 places: the ring wrapped
    assert (experts[:400] >= 0).all() and (experts[400:] == -1).all()  # greedy's own plan is never masked
    has = experts[:400] >= 0
    assert np.array_equal(actions[:400][has], experts[:400][has])
    # the same environment seed, acted by the demonstrator adapter alone: the same first 400 actions
    env = UavAoIEnv(scenario="scenarios/tiny.toml", predictor="genie", horizon=40)
    _, info = env.reset(seed=DEMO["seed"])
    guide, acted = Demonstrator("greedy", env.view), []
    while len(acted) < 400:
        a = guide.action(info["uav"], info["action_mask"])
        a = int(np.flatnonzero(info["action_mask"])[0]) if a is None else a
        acted.append(a)
        _, _, _, done, info = env.step(a)
        if done:
            _, info = env.reset()
    assert np.array_equal(np.array(acted)[has], experts[:400][has])


def test_demonstration_runs_resume_bit_identically(tmp_path):
    from policies.dqn import checkpoint
    from policies.dqn.train import train

    train("scenarios/tiny.toml", "genie", table1(DEMO), tmp_path / "a")
    train("scenarios/tiny.toml", "genie", table1(DEMO), tmp_path / "b", stop_after=300)  # inside the demonstrations
    assert train("scenarios/tiny.toml", "genie", table1(DEMO), tmp_path / "b").resumed_from > 0
    wa, wb = checkpoint.load(tmp_path / "a"), checkpoint.load(tmp_path / "b")
    for k in wa["q"]:
        assert torch.equal(wa["q"][k], wb["q"][k]), k
    assert torch.equal(wa["replay"]["experts"], wb["replay"]["experts"])


def test_the_margin_loss_makes_q_imitate_the_demonstrations(tmp_path):
    """Trained mostly on demonstrations, Q's greedy action is the demonstrator's on most demonstrated states;
    with demo.weight = 0 (TD alone on the same data) it is not. (Rewards scaled by 0.01 so the margin, in Q's
    units, is not drowned by TD errors of tens: with reward_scale = 1 the agreement was 25 %.)"""
    from policies.dqn import checkpoint
    from policies.dqn.agent import DqnPolicy
    from policies.dqn.train import train

    agree = {}
    for w in (0.0, 5.0):
        kw = {**DEMO, "total_timesteps": 2500, "demo.steps": 2000, "update.buffer_size": 2500,
              "update.train_frequency": 1, "demo.weight": w, "update.learning_rate": 1e-3, "update.reward_scale": 0.01}
        train("scenarios/tiny.toml", "genie", table1(kw), tmp_path / str(w))
        replay = checkpoint.load(tmp_path / str(w))["replay"]
        has = replay["experts"][:2000] >= 0
        policy = DqnPolicy.load(tmp_path / str(w))
        with torch.no_grad():
            q = policy.q(replay["obs"][:2000][has])
        agree[w] = float((q.argmax(1) == replay["experts"][:2000][has]).float().mean())
    # bounds: 4 sd from the agreements' means over training seeds 3-8 (demo.weight 5: 0.990, sd 0.008;
    # 0: 0.13, sd 0.065)
    assert agree[5.0] > 0.95 and agree[0.0] < 0.4, agree


def test_demo_settings_are_checked():
    with pytest.raises(DesimError, match="demo.policy: must be one of 'greedy', got 'tdma'"):
        table1({"demo.policy": "tdma"})
    with pytest.raises(DesimError, match=r"^demo: switched off \(none\) and given demo\.steps, demo\.margin; keep one$"):
        table1({"demo": None, "demo.steps": 10, "demo.margin": 0.1})
    with pytest.raises(DesimError, match="demo.steps"):
        table1({"demo.policy": "greedy", "total_timesteps": 1000, "demo.steps": 1000})
    with pytest.raises(DesimError, match="demo.margin: expected a number"):
        table1({"demo.policy": "greedy", "demo.margin": "wide"})
    with pytest.raises(DesimError, match="demo.margin: must be > 0"):
        table1({"demo.policy": "greedy", "demo.margin": 0.0})
    with pytest.raises(DesimError, match="demo.steps: expected a whole number"):
        table1({"demo.policy": "greedy", "demo.steps": True})
    with pytest.raises(DesimError, match="update.buffer_size"):  # a one-line error, not a TypeError from the bound
        table1({"demo.policy": "greedy", "update.buffer_size": "big"})
    with pytest.raises(DesimError, match=r"raise the steps \(--steps\)"):
        table1({"demo.policy": "greedy", "total_timesteps": 4000})
    # every setting enters the digest, at its default or not
    assert DqnConfig().digest() != table1({"update.learning_rate": 4.0001e-4}).digest()
    assert DqnConfig().digest() == DqnConfig.from_recipe("table1").digest() != DqnConfig.from_recipe("tuned").digest()


# -- the options as callbacks (policies/dqn/callbacks.py) ---------------------------------------------

def test_tensorboard_callback_logs_the_csv_rows_and_purges_on_resume(tmp_path, monkeypatch):
    """With a stand-in SummaryWriter: one scalar per log.csv field and row, closed at the end; a resumed
    run opens the writer at its checkpoint's step (purge_step), as log.csv is cut back there."""
    import csv
    import sys
    import types

    from policies.dqn.train import LOG_FIELDS, train

    calls = []

    class Writer:
        def __init__(self, folder, purge_step=None):
            calls.append(("open", folder, purge_step))

        def add_scalar(self, tag, value, step):
            calls.append(("scalar", tag, step))

        def close(self):
            calls.append(("close",))

    fake = types.ModuleType("torch.utils.tensorboard")
    fake.SummaryWriter = Writer
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", fake)
    cfg = table1({"total_timesteps": 600, "horizon": 40, "update.learning_starts": 100, "update.buffer_size": 1000,
                  "seed": 2})
    train("scenarios/tiny.toml", "genie", cfg, tmp_path / "r", tensorboard=tmp_path / "tb", stop_after=350)
    assert calls[0] == ("open", str(tmp_path / "tb"), None)
    from policies.dqn import checkpoint

    resumed_at = checkpoint.load(tmp_path / "r")["step"]
    assert 0 < resumed_at < 350
    train("scenarios/tiny.toml", "genie", cfg, tmp_path / "r", tensorboard=tmp_path / "tb")
    opens = [c for c in calls if c[0] == "open"]
    assert opens[1][2] == resumed_at
    assert calls[-1] == ("close",)
    with open(tmp_path / "r" / "log.csv") as fh:
        steps = [int(r["step"]) for r in csv.DictReader(fh)]
    after = [c for c in calls[calls.index(opens[1]):] if c[0] == "scalar"]
    assert [c[2] for c in after[:: len(LOG_FIELDS) - 2]] == [s for s in steps if s > resumed_at]
    assert {c[1] for c in after} == {f"train/{f}" for f in LOG_FIELDS[2:]}
