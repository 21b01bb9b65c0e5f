"""`desim-uav predict`: contract, KPIs, memory and clear errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from desim_uav.prediction.synthetic import sample_activity

EXE = [sys.executable, "-m", "desim_cli.main"]


def make_trace(path, slots=3000, d=6, k=2, seed=0, **override):
    rng = np.random.default_rng(seed)
    eps_on, eps_off = np.array([0.05, 0.1])[:k], np.array([0.1, 0.05])[:k]
    p = np.where(rng.random((d, k)) < 0.5, rng.uniform(0.8, 1, (d, k)), 0.0)
    p[:, 0] = np.maximum(p[:, 0], 0.3)  # every device can be active
    W, S = sample_activity(eps_on, eps_off, p, slots, seed)
    arrays = {"S": S, "W": W, "eps_on": eps_on, "eps_off": eps_off, "activation": p}
    arrays.update(override)
    np.savez(path, **arrays)
    return path


def run(*argv):
    return subprocess.run(EXE + list(argv), capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("predictor", ["fa", "bayes"])
def test_predict_json_contract(tmp_path, predictor):
    tr = make_trace(tmp_path / "t.npz")
    out = tmp_path / "p.npz"
    r = run("predict", "--trace", str(tr), "--predictor", predictor, "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    k = json.loads(r.stdout)
    for key in ("mse_vs_previous_state", "mse_vs_current_state", "mse_vs_previous_state_all_rows",
                "mse_vs_current_state_all_rows", "accuracy", "active", "silent", "confusion", "train_slots",
                "train_seconds", "peak_rss_mb"):
        assert key in k
    # the previous-state reading has no floor from the flips of slot t, so it is the smaller one
    assert 0 <= k["mse_vs_previous_state"] < k["mse_vs_current_state"]
    for cls in ("active", "silent"):
        assert set(k[cls]) == {"precision", "recall", "f1"}
    assert sum(map(sum, k["confusion"])) == (3000 - 1500) * 6
    assert k["peak_rss_mb"] < 150
    z = np.load(out)
    assert z["prob"].shape == (3000, 6) and np.all((z["prob"] >= 0) & (z["prob"] <= 1))
    # the per-slot curves average to the all-rows MSEs; row 0 has no S(-1)
    assert np.isnan(z["mse_t_vs_previous_state"][0])
    assert np.nanmean(z["mse_t_vs_previous_state"]) == pytest.approx(k["mse_vs_previous_state_all_rows"], rel=1e-9)
    assert np.mean(z["mse_t_vs_current_state"]) == pytest.approx(k["mse_vs_current_state_all_rows"], rel=1e-9)


def test_fa_and_filter_runs_do_not_import_torch(tmp_path):
    tr = make_trace(tmp_path / "t.npz", slots=500)
    code = (
        "import sys; from desim_cli.main import main; "
        f"rc = main(['predict', '--trace', {str(tr)!r}, '--predictor', 'bayes', '--out', {str(tmp_path / 'p.npz')!r}]); "
        "assert 'torch' not in sys.modules, 'torch was imported'; sys.exit(rc)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_fit_recovers_parameters(tmp_path):
    tr = make_trace(tmp_path / "t.npz", slots=8000, d=5, k=2, seed=3)
    r = run("predict", "--trace", str(tr), "--predictor", "bayes", "--fit", "--train-slots", "6000", "--out", str(tmp_path / "p.npz"), "--json")
    assert r.returncode == 0, r.stderr
    fit = json.loads(r.stdout)["fit"]
    # tolerances: 4 sd of the Baum-Welch estimates over 30 traces of this model (sample seeds 100-129, same
    # p_dk, 6000 training slots): sd(eps_on) = (0.0039, 0.0074), sd(eps_off) = (0.0071, 0.0040), means
    # within 0.003 of the truth; the largest p_dk error had mean 0.026, sd 0.013 (largest seen 0.064)
    assert np.all(np.abs(np.subtract(fit["eps_on"], [0.05, 0.1])) <= [0.016, 0.03]), fit
    assert np.all(np.abs(np.subtract(fit["eps_off"], [0.1, 0.05])) <= [0.03, 0.016]), fit
    assert fit["max_abs_error_activation"] < 0.026 + 4 * 0.013


def test_lstm_predict_records_losses(tmp_path):
    tr = make_trace(tmp_path / "t.npz", slots=2400)
    out = tmp_path / "p.npz"
    r = run("predict", "--trace", str(tr), "--predictor", "lstm", "--train-slots", "1600", "--binary", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    k = json.loads(r.stdout)
    assert k["train_slots"] == 1600 and k["peak_rss_mb"] < 600
    z = np.load(out)
    assert len(z["train_loss"]) == len(z["val_loss"]) == k["epochs"]
    assert set(np.unique(z["prob"])) <= {0.0, 1.0}


@pytest.mark.parametrize(
    "override, words",
    [
        ({"activation": np.ones((5, 2))}, "shapes disagree"),
        ({"S": np.zeros((3000, 3), np.int8)}, "shapes disagree"),
        ({"eps_off": np.array([0.1, 0.1, 0.1])}, "shapes disagree"),
    ],
)
def test_trace_shape_errors(tmp_path, override, words):
    tr = make_trace(tmp_path / "t.npz", **override)
    r = run("predict", "--trace", str(tr), "--predictor", "fa", "--out", str(tmp_path / "p.npz"))
    assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr


def test_missing_and_foreign_files(tmp_path):
    r = run("predict", "--trace", str(tmp_path / "nope.npz"), "--predictor", "fa", "--out", str(tmp_path / "p.npz"))
    assert r.returncode == 2 and "does not exist" in r.stderr
    bad = tmp_path / "bad.npz"
    bad.write_text("not a zip")
    r = run("predict", "--trace", str(bad), "--predictor", "fa", "--out", str(tmp_path / "p.npz"))
    assert r.returncode == 2 and "not a readable .npz" in r.stderr
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    r = run("predict", "--trace", str(tmp_path / "other.npz"), "--predictor", "fa", "--out", str(tmp_path / "p.npz"))
    assert r.returncode == 2 and "missing trace arrays" in r.stderr
    r = run("predict", "--trace", str(make_trace(tmp_path / "t.npz")), "--predictor", "fa", "--train-slots", "3000", "--out", str(tmp_path / "p.npz"))
    assert r.returncode == 2 and "--train-slots" in r.stderr


@pytest.mark.parametrize("argv, words", [
    (["--predictor", "fa", "--fit", "--seed", "-1"], "--seed: expected a whole number >= 0"),
    (["--predictor", "lstm", "--fit"], "--fit estimates the FA's eps and p_dk"),
])
def test_options_that_cannot_apply_are_one_line_errors(tmp_path, argv, words):
    tr = make_trace(tmp_path / "t.npz", slots=400)
    r = run("predict", "--trace", str(tr), *argv, "--out", str(tmp_path / "p.npz"))
    assert r.returncode == 2 and words in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "p.npz").exists()
