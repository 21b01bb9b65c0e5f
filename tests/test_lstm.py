"""The LSTM predictor: against the exact Bayesian filter, early stopping, determinism, online stepping."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from desim_uav.errors import DesimError
from desim_uav.prediction.forward import predict
from desim_uav.prediction.joint import JointChain
from desim_uav.prediction.synthetic import sample_activity

torch = pytest.importorskip("torch")

from desim_uav.prediction.lstm import LstmConfig, LstmModel  # noqa: E402

NOISY_FAST = Path(__file__).resolve().parents[1] / "scenarios" / "noisy_fast.toml"


def held_out_run(scenario, slots=10_000, seed=0, config=None):
    """The ``predict`` CLI's protocol: train on the first half of a trace, score the second half."""
    from desim_uav.scenario import load_scenario
    from desim_uav.world import build_world

    world = build_world(load_scenario(scenario))
    w, _ = sample_activity(world.eps_on, world.eps_off, world.activation, slots, seed)
    n = slots // 2
    model = LstmModel(w.shape[1], config or LstmConfig())
    rep = model.fit(w[:n])
    exact = predict(JointChain.from_params(world.eps_on, world.eps_off, world.activation), w, "bayes")
    held = slice(n, None)

    def acc(p):
        return float(((p[held] > 0.5) == w[held]).mean())

    return {"lstm": acc(model.predict(w)), "exact": acc(exact), "report": rep, "model": model}


@pytest.fixture(scope="module")
def noisy_fast():
    return held_out_run(NOISY_FAST)


def test_lstm_matches_exact_filter_on_fast_noisy_traffic(noisy_fast):
    # events switch every 10-33 slots, p_dk ~ U(0.3, 0.95). Bounds measured on other traces of this
    # protocol: the exact filter's accuracy over sample seeds 0-29 has mean 0.814, sd 0.0043 (99.9 % band:
    # 3.3 sd); the LSTM's gap to it over seeds 0-7 has mean -0.0019, sd 0.0008: -0.005 is mean - 4 sd
    assert abs(noisy_fast["exact"] - 0.814) < 3.3 * 0.0043, noisy_fast
    assert noisy_fast["lstm"] >= noisy_fast["exact"] - 0.005, noisy_fast


def test_early_stopping_stops_on_the_validation_curve(noisy_fast):
    rep, cfg = noisy_fast["report"], noisy_fast["model"].config
    epochs = len(rep.val_loss)
    assert rep.stopped_early and epochs < cfg.max_epochs  # the cap is a safety bound, not the stop
    assert rep.best_epoch < epochs - 1 and epochs == rep.best_epoch + cfg.patience + 1
    assert rep.val_loss[rep.best_epoch] == min(rep.val_loss)
    assert rep.val_loss[rep.best_epoch] < rep.val_loss[0] and len(rep.train_loss) == epochs
    assert rep.train_slots == 5000 and rep.seconds > 0


def test_lstm_learns_and_is_deterministic():
    p = np.array([[0.9, 0.0], [0.0, 0.9], [0.8, 0.8], [0.9, 0.0]])
    ch = JointChain.from_params([0.05, 0.05], [0.05, 0.05], p)
    w, _ = sample_activity(ch.eps_on, ch.eps_off, p, 6000, 1)
    cfg = LstmConfig(max_epochs=30, seq_len=100, seed=3)
    m1 = LstmModel(4, cfg)
    rep = m1.fit(w[:4000])
    assert rep.val_loss[rep.best_epoch] < rep.val_loss[0]  # it learns
    p1 = m1.predict(w)
    held = slice(4000, None)
    acc = ((p1[held] > 0.5) == w[held]).mean()
    base = max(w[held].mean(), 1 - w[held].mean())  # always guessing the majority class
    exact = ((predict(ch, w, "bayes")[held] > 0.5) == w[held]).mean()
    assert acc > base + 0.2 and acc > exact - 0.02, (acc, base, exact)
    short = LstmConfig(max_epochs=3, seq_len=100, seed=3)  # determinism on a short training: every epoch is the same
    m2, m2b = LstmModel(4, short), LstmModel(4, short)
    rep2, rep2b = m2.fit(w[:4000]), m2b.fit(w[:4000])
    p2 = m2.predict(w)
    np.testing.assert_array_equal(p2, m2b.predict(w))  # seeded: bit-identical on CPU
    assert rep2.val_loss == rep2b.val_loss and rep2.best_epoch == rep2b.best_epoch
    assert rep2.val_loss == rep.val_loss[:3]  # the long training's first epochs are these
    for (k, a), b in zip(m2.net.state_dict().items(), m2b.net.state_dict().values(), strict=True):
        assert torch.equal(a, b), k
    m3 = LstmModel(4, LstmConfig(max_epochs=3, seq_len=100, seed=4))
    m3.fit(w[:4000])
    assert not np.array_equal(m3.predict(w), p2)  # the seed matters
    # online stepping gives the batch predictions for the first chunk
    m1.config.burn_in = 0
    first = m1.predict(w[:50])
    online = [m1.start()] + [m1.step(w[t]) for t in range(49)]
    np.testing.assert_allclose(np.array(online), first, atol=1e-5)
    assert torch.get_num_threads() == 1


def test_too_short_a_training_trace_is_a_clear_error():
    w = np.zeros((150, 3), dtype=np.int8)
    with pytest.raises(DesimError, match="LSTM training needs at least 192 slots, got 150"):
        LstmModel(3).fit(w)
    with pytest.raises(DesimError, match="expected T x 4"):
        LstmModel(4).fit(w)


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["paper", "paper-slow", "bursty", "memoryless"])
def test_lstm_matches_exact_filter_on_the_presets(preset):
    r = held_out_run(preset)
    rep = r["report"]
    assert r["lstm"] >= r["exact"] - 0.005, (preset, r["lstm"], r["exact"])
    assert rep.stopped_early and rep.best_epoch < len(rep.val_loss) - 1


def test_simulation_lstm_trains_on_the_scenarios_holding_law(monkeypatch):
    """LstmPredictor draws its training traffic with the scenario's holding law, one model per law."""
    from desim_uav.prediction import lstm as lstm_mod
    from desim_uav.prediction import synthetic
    from desim_uav.scenario import preset
    from desim_uav.world import build_world

    seen = []
    real = synthetic.sample_activity

    def spy(*args, **kwargs):
        seen.append((kwargs.get("holding"), kwargs.get("holding_cv")))
        return real(*args, **kwargs)

    monkeypatch.setattr(synthetic, "sample_activity", spy)
    monkeypatch.setattr(lstm_mod, "_CACHE", {})
    cfg = lstm_mod.LstmConfig(max_epochs=1)
    for law in ("geometric", "deterministic", "lognormal"):
        world = build_world(preset("paper").override({"events.holding": law, "events.holding_cv": 0.3}))
        lstm_mod.LstmPredictor(train_slots=400, config=cfg).reset(world)
    assert seen == [("geometric", 0.3), ("deterministic", 0.3), ("lognormal", 0.3)]
    assert len(lstm_mod._CACHE) == 3


def test_simulation_lstm_hands_on_the_predicted_activity_vector(monkeypatch):
    """Default: W(t) = 1{p > 0.5}, the paper's LSTM-DRL state; "probability": p itself. Same model, same p."""
    from desim_uav.prediction import lstm as lstm_mod
    from desim_uav.scenario import preset
    from desim_uav.world import build_world

    monkeypatch.setattr(lstm_mod, "_CACHE", {})
    cfg = lstm_mod.LstmConfig(max_epochs=2)
    sc = preset("paper")
    rng = np.random.default_rng(0)
    w = rng.random((30, sc.devices.count)) < 0.5
    seen = rng.random((30, sc.devices.count)) < 0.5
    outs = {}
    for mode in ("binary", "probability"):
        pred = lstm_mod.LstmPredictor(train_slots=400, config=cfg)
        pred.reset(build_world(sc.override({"observation.lstm_output": mode})))
        rows = [pred.prob().copy()]
        for t in range(30):
            pred.update(w[t], seen[t])  # served-only feedback: unseen devices enter as the model's belief
            rows.append(pred.prob().copy())
        outs[mode] = np.array(rows)
    assert len(lstm_mod._CACHE) == 1  # one trained model serves both
    p = outs["probability"]
    assert np.all((p > 0) & (p < 1))
    np.testing.assert_array_equal(outs["binary"], (p > 0.5).astype(float))
