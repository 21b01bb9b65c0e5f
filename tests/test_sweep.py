"""Sweeps: spec validation, the product, run == simulate, resume, failures, kill, Ray."""

from __future__ import annotations

import contextlib
import csv
import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

import analysis.experiment
import analysis.sweep.backends
from analysis.sweep import SweepStore, expand, load_spec, open_sweep
from analysis.sweep.spec import parse_spec
from desim_cli.main import main
from desim_uav.atomic import is_temporary
from desim_uav.errors import DesimError, ScenarioError
from desim_uav.metrics import SUMMARY_METRICS
from desim_uav.scenario import load_scenario


def spec_text(policies=("random", "greedy@fa"), seeds=(0, 1), slots=300, vary=None, extra="") -> str:
    vary = {"devices.count": [5, 8]} if vary is None else vary
    lines = [
        'scenario = "paper"',
        f"policies = {json.dumps(list(policies))}",
        f"seeds = {list(seeds)}",
        f"slots = {slots}",
        extra,
    ]
    if vary:
        lines.append("[vary]")
        lines += [f'"{k}" = {json.dumps(v)}' for k, v in vary.items()]
    return "\n".join(lines) + "\n"


def write_spec(tmp_path: Path, name="spec.toml", **kw) -> str:
    p = tmp_path / name
    p.write_text(spec_text(**kw))
    return str(p)


def sweep(spec: str, out: Path, **kw):
    sw, _ = open_sweep(spec, str(out), **kw)
    return sw.run(), sw


def counting_execute(monkeypatch) -> list[str]:
    """Count the runs the in-process backend executes (by policy/seed)."""
    calls: list[str] = []
    real = analysis.sweep.backends.execute

    def wrapped(task):
        calls.append(task["run_id"])
        return real(task)

    monkeypatch.setattr(analysis.sweep.backends, "execute", wrapped)
    return calls


# -- spec -----------------------------------------------------------------------------------


def test_bad_spec_lists_every_error_on_its_own_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'scenario = "paper"\npolices = ["random"]\nseeds = [0, -1]\nslots = 0\n'
        '[vary]\n"devices.cont" = [5]\n"uav.count" = []\n'
    )
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert all(line.startswith("desim-uav: error: ") for line in err), err
    text = "\n".join(err)
    for words in (
        "polices: unknown key (did you mean 'policies'?)",
        "policies: missing",
        "seeds[1]: must be >= 0, got -1",
        "slots: must be >= 1, got 0",
        "not a scenario key (did you mean 'devices.count'?)",
        'vary."uav.count": expected a non-empty list',
    ):
        assert words in text, (words, text)
    assert len(err) == 6
    assert not (tmp_path / "o").exists()


def test_every_invalid_combination_is_reported(tmp_path):
    data = tomllib.loads(spec_text(vary={"uav.count": [0, 1, -2], "events.eps_on": [[0.1, 0.2, 0.3], [1.5, 0.2, 0.3]]}))
    with pytest.raises(ScenarioError) as exc:
        parse_spec(data, tmp_path)
    lines = exc.value.lines()
    # uav.count 0 and -2 fail with either eps list; eps_on 1.5 fails with uav.count = 1 too: 5 combinations
    bad = {ln.split(":")[0] for ln in lines}
    assert len(bad) == 5, lines
    assert any("uav.count: must be >= 1" in ln for ln in lines)
    assert any("events.eps_on[0]: is a probability" in ln for ln in lines)


def test_cli_spec_file_and_scenario_path_errors(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "does not exist" in capsys.readouterr().err
    p = tmp_path / "s.toml"
    p.write_text('scenario = "missing.toml"\npolicies = ["nosuch", "tdma@oracle"]\nseeds = [0]\nslots = 10\n')
    assert main(["sweep", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert f"scenario 'missing.toml': scenario file {str(tmp_path / 'missing.toml')!r} does not exist" in err
    assert "policies[0]: unknown policy 'nosuch'" in err and "policies[1]: unknown predictor 'oracle'" in err
    assert main(["sweep", str(p)]) == 2 and "required: --out" in capsys.readouterr().err
    assert main(["sweep", "status"]) == 2 and "required: DIR" in capsys.readouterr().err
    spec = write_spec(tmp_path)
    assert main(["sweep", spec, "--out", str(tmp_path / "o"), "--address", "x:1"]) == 2
    assert "--address needs --backend ray" in capsys.readouterr().err
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    assert main(["sweep", spec, "--out", str(tmp_path / "busy")]) == 2
    assert "is not empty and holds no sweep" in capsys.readouterr().err


def test_ray_missing_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    assert main(["sweep", write_spec(tmp_path), "--out", str(tmp_path / "o"), "--backend", "ray"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ['desim-uav: error: --backend ray needs Ray: pip install -e ".[ray]"']


def test_product_and_content_ids(tmp_path):
    spec = load_spec(write_spec(tmp_path, policies=("random", "tdma", "greedy"), seeds=(0, 4),
                                vary={"devices.count": [5, 8, 12], "uav.count": [1, 2]}))
    runs = expand(spec)
    assert len(runs) == 3 * 2 * 3 * 2
    assert len({r.run_id for r in runs}) == len(runs)
    combos = {(r.policy, r.seed, r.vary) for r in runs}
    assert len(combos) == len(runs)
    for r in runs:
        sc = load_scenario(tomllib.loads(r.scenario_toml))
        assert sc.devices.count == dict(r.vary)["devices.count"] and sc.uav.count == dict(r.vary)["uav.count"]
    # the same runs listed in another order get the same ids
    other = expand(load_spec(write_spec(tmp_path, name="b.toml", policies=("greedy", "random", "tdma"), seeds=(4, 0),
                                        vary={"uav.count": [2, 1], "devices.count": [12, 8, 5]})))
    assert {r.run_id for r in other} == {r.run_id for r in runs}
    assert load_spec(str(tmp_path / "b.toml")).hash != spec.hash


# -- runs, store, resume ----------------------------------------------------------------


def test_run_equals_simulate_json(tmp_path, capsys):
    spec = write_spec(tmp_path, policies=("greedy@fa",), seeds=(3,), slots=250, vary={"devices.count": [7]},
                      extra="warmup = 20")
    out, sw = sweep(spec, tmp_path / "o")
    assert out.done == 1
    run = sw.plan[0]
    rec = sw.store.record(run.run_id)
    scen = tmp_path / "resolved.toml"
    scen.write_text(run.scenario_toml)
    argv = ["simulate", "-s", str(scen), "-p", "greedy@fa", "--seed", "3", "--slots", "250", "--warmup", "20", "--json"]
    capsys.readouterr()
    assert main(argv) == 0
    assert rec["summary"] == json.loads(capsys.readouterr().out)
    s = sw.store.series(run.run_id)
    assert len(s["avg_age"]) == 250 - 20
    assert s["cum_regret"][-1] == rec["summary"]["accumulative_regret"]
    assert np.isclose(s["avg_age"].mean(), rec["summary"]["ergodic_age"])


def test_results_csv_resume_and_status(tmp_path, monkeypatch, capsys):
    calls = counting_execute(monkeypatch)
    spec = write_spec(tmp_path)
    out, sw = sweep(spec, tmp_path / "o")
    assert (out.done, out.failed, out.skipped, out.total) == (8, 0, 0, 8)
    assert len(calls) == 8
    with open(tmp_path / "o" / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 8
    for col in ("run_id", "policy", "seed", "devices.count", *SUMMARY_METRICS):
        assert col in rows[0], col
    assert {(r["policy"], r["seed"], r["devices.count"]) for r in rows} == {
        (p, s, d) for p in ("random", "greedy@fa") for s in ("0", "1") for d in ("5", "8")
    }
    assert all(float(r["ergodic_age"]) > 0 for r in rows)
    man = json.loads((tmp_path / "o" / "manifest.json").read_text())
    assert man["spec_hash"] == load_spec(spec).hash and man["versions"]["numpy"] == np.__version__
    assert man["spec"]["policies"] == ["random", "greedy@fa"]
    mtimes = {f: f.stat().st_mtime_ns for f in (tmp_path / "o" / "runs").iterdir()}
    csv_before = (tmp_path / "o" / "results.csv").read_bytes()
    # rerun: nothing executes, no run file is rewritten, results.csv is unchanged
    out2, _ = sweep(spec, tmp_path / "o")
    assert (out2.done, out2.skipped) == (0, 8) and len(calls) == 8
    assert {f: f.stat().st_mtime_ns for f in (tmp_path / "o" / "runs").iterdir()} == mtimes
    assert (tmp_path / "o" / "results.csv").read_bytes() == csv_before
    capsys.readouterr()
    assert main(["sweep", "status", str(tmp_path / "o")]) == 0
    assert "8 runs: 8 done, 0 failed, 0 pending" in capsys.readouterr().out


def test_changed_spec_is_refused_unless_forced(tmp_path, monkeypatch, capsys):
    calls = counting_execute(monkeypatch)
    spec = write_spec(tmp_path, policies=("random", "tdma"), seeds=(0,))
    sweep(spec, tmp_path / "o")
    assert len(calls) == 4
    write_spec(tmp_path, policies=("random",), seeds=(0, 1))  # drop tdma, add seed 1
    capsys.readouterr()
    assert main(["sweep", spec, "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds results of a different spec" in err[0] and "--force" in err[0]
    assert len(calls) == 4
    assert main(["sweep", spec, "--out", str(tmp_path / "o"), "--force", "--no-progress"]) == 0
    assert len(calls) == 6  # only the two seed-1 runs are new; random seed 0 is kept
    assert "kept 2 finished runs" in capsys.readouterr().err
    stale = list((tmp_path / "o" / "stale").glob("*/runs/*.npz"))
    assert len(stale) == 2  # tdma's runs, set aside, not deleted
    st = SweepStore(tmp_path / "o").status()
    assert (len(st.done), len(st.pending), st.total) == (4, 0, 4)


def test_failing_run_is_recorded_retried_a_bounded_number_of_times_and_resumed(tmp_path, monkeypatch, capsys):
    real = analysis.experiment.run_seeds  # what a worker runs a task's seeds with (one seed: a baseline's run)
    attempts = []

    def flaky(sc, policy, slots, seeds, *a, **kw):
        if 1 in seeds and policy == "tdma":
            attempts.append(1)
            raise RuntimeError("boom for tdma seed 1\nsecond line")
        return real(sc, policy, slots, seeds, *a, **kw)

    monkeypatch.setattr(analysis.experiment, "run_seeds", flaky)
    spec = write_spec(tmp_path, policies=("tdma", "random"), seeds=(0, 1), vary={})
    capsys.readouterr()
    assert main(["sweep", spec, "--out", str(tmp_path / "o"), "--retries", "2", "--no-progress"]) == 1
    assert len(attempts) == 3  # 1 + 2 retries, then it gives up
    assert "1 runs failed" in capsys.readouterr().err
    with open(tmp_path / "o" / "results.csv", newline="") as fh:
        assert len(list(csv.DictReader(fh))) == 3  # the others finished
    assert main(["sweep", "status", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "4 runs: 3 done, 1 failed, 0 pending" in out
    assert "tdma seed=1 (3 attempts): RuntimeError: boom for tdma seed 1" in out and "second line" not in out
    # the next invocation tries it again, with its own bound; attempts add up
    assert main(["sweep", spec, "--out", str(tmp_path / "o"), "--retries", "0", "--no-progress"]) == 1
    assert len(attempts) == 4
    capsys.readouterr()
    assert main(["sweep", "status", str(tmp_path / "o"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["failed"][0]["attempts"] == 4
    # the cause fixed, a rerun completes it and clears the error record
    monkeypatch.setattr(analysis.experiment, "run_seeds", real)
    assert main(["sweep", spec, "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    assert not list((tmp_path / "o" / "runs").glob("*.error.json"))
    assert len(SweepStore(tmp_path / "o").status().done) == 4


#: the interpreter with SIGINT and SIGTERM at their defaults, whatever this suite inherited (a background
#: job of a non-interactive shell, or nohup, starts with SIGINT ignored, and an exec'd child keeps that)
DEFAULT_SIGNALS = [sys.executable, "-c",
                   "import os, signal, sys\n"
                   "for s in (signal.SIGINT, signal.SIGTERM):\n"
                   "    signal.signal(s, signal.SIG_DFL)\n"
                   "signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})\n"
                   "os.execv(sys.executable, [sys.executable, *sys.argv[1:]])"]
#: what the test allows a stopping sweep beyond the CLI's own bound (desim_cli.signals.GRACE_S); it is
#: only reached when that bound is broken, so it never decides a pass
SAFETY_S = 60


def _stop_when_paused(cmd: list[str], sig: int) -> tuple[subprocess.Popen, str, float]:
    """Start ``cmd`` held after its first run (the runner's test hook), signal it once it says so;
    returns the process, its stderr and the seconds from the signal to its exit."""
    from analysis.sweep.scheduler import PAUSE_ENV

    # a session of its own: its pool workers can be reaped with it, whatever the signal did to the driver
    proc = subprocess.Popen(DEFAULT_SIGNALS + ["-m", "desim_cli.main", *cmd], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, PAUSE_ENV: "1"},
                            start_new_session=True)
    lines = []
    try:
        for line in proc.stderr:  # blocks until the driver is held; EOF if it died first
            lines.append(line)
            if line.startswith(PAUSE_ENV):
                break
        assert proc.poll() is None, "".join(lines)
        t0 = time.monotonic()
        proc.send_signal(sig)
        try:
            proc.wait(timeout=SAFETY_S)
        except subprocess.TimeoutExpired:
            pytest.fail(f"the sweep did not exit within {SAFETY_S} s of signal {sig}")
        wait_s = time.monotonic() - t0
        if sig != signal.SIGKILL:  # the driver ended its workers, so the pipe reaches its end
            lines.append(proc.stderr.read())
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)  # a SIGKILLed driver's orphaned workers
        proc.wait()
        proc.stderr.close()
    return proc, "".join(lines), wait_s


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
@pytest.mark.parametrize("jobs", [1, 2])
def test_killed_or_interrupted_sweep_resumes_to_the_same_results(tmp_path, sig, jobs):
    """Stopped mid-way by any signal, on both backends, a sweep keeps its finished runs and resumes
    to the uninterrupted sweep's bytes; SIGINT and SIGTERM exit cleanly, within the CLI's bound."""
    from desim_cli.signals import GRACE_S

    n_runs = 4
    spec = write_spec(tmp_path, policies=("greedy@fa",), seeds=tuple(range(n_runs)), slots=600, vary={})
    sweep(spec, tmp_path / "ref")
    reference = (tmp_path / "ref" / "results.csv").read_bytes()
    out = tmp_path / "stopped"
    proc, err, wait_s = _stop_when_paused(["sweep", spec, "--out", str(out), "--jobs", str(jobs), "--no-progress"], sig)
    done = len(SweepStore(out).status().done)
    # held after one settled run; with two workers a second may finish before the signal lands
    assert 1 <= done <= min(jobs, n_runs - 1), done
    leftover = [f.name for f in (out / "runs").iterdir() if not f.name.endswith(".npz")]
    if sig == signal.SIGKILL:
        # only whole .npz files count as runs; SIGKILL mid-write may leave a temporary of the atomic
        # writer (desim_uav/atomic.py), which the resumed sweep removes
        assert proc.returncode == -signal.SIGKILL
        assert all(is_temporary(n) for n in leftover), leftover
    else:
        assert proc.returncode == 128 + sig, err
        assert "rerun the same command to resume" in err, err
        assert wait_s < GRACE_S + 2.0, f"{wait_s:.1f} s from the signal to the exit"
        assert not leftover, leftover
        with open(out / "results.csv", newline="") as fh:  # written on the way out
            assert len(list(csv.DictReader(fh))) == done
    res, _ = sweep(spec, out)
    assert res.skipped == done and res.done == n_runs - done
    assert (out / "results.csv").read_bytes() == reference
    assert not [f for f in out.rglob("*") if is_temporary(f.name)]


@pytest.mark.parametrize("state", ["runs folder only", "manifest temporary", "manifest only"])
def test_a_store_whose_creation_was_interrupted_resumes(tmp_path, state):
    """Whatever a creation cut short leaves (a hidden temporary, the manifest without runs/), the
    same command goes on: the folder is not refused as foreign."""
    spec = write_spec(tmp_path, seeds=(0,), vary={})
    sweep(spec, tmp_path / "ref")
    out = tmp_path / "o"
    if state == "manifest only":
        sw, _ = open_sweep(spec, str(out))
        for f in (out / "runs").iterdir():
            f.unlink()
        (out / "runs").rmdir()
    else:
        (out / "runs").mkdir(parents=True)
        if state == "manifest temporary":
            (out / ".manifest.json.0123456789abcdef.tmp").write_text('{"spec": ')
            (out / "runs" / ".x.npz.fedcba9876543210.tmp").write_bytes(b"PK")
    res, _ = sweep(spec, out)
    assert res.done == 2
    assert (out / "results.csv").read_bytes() == (tmp_path / "ref" / "results.csv").read_bytes()
    assert sorted(f.name for f in out.iterdir()) == ["manifest.json", "results.csv", "runs"]


def test_a_folder_with_foreign_files_or_a_file_is_refused(tmp_path):
    spec = write_spec(tmp_path, seeds=(0,), vary={})
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("x")
    (tmp_path / "file").write_text("x")
    with pytest.raises(DesimError, match="not empty and holds no sweep"):
        open_sweep(spec, str(tmp_path / "mine"))
    with pytest.raises(DesimError, match="is a file"):
        open_sweep(spec, str(tmp_path / "file"))
    assert (tmp_path / "mine" / "notes.txt").read_text() == "x"


# -- backends ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ray_local():
    """One local Ray instance with 2 CPUs for the module; the sweep uses it and leaves it running."""
    os.environ.setdefault("RAY_DISABLE_USAGE_STATS", "1")
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield ray
    ray.shutdown()


@pytest.mark.slow
def test_backends_give_byte_identical_results_csv(tmp_path, ray_local):
    spec = write_spec(tmp_path)
    sweep(spec, tmp_path / "inproc", jobs=1)
    pool, _ = sweep(spec, tmp_path / "pool", jobs=2)
    ray_res, sw = sweep(spec, tmp_path / "ray", backend="ray", jobs=2)
    assert pool.done == ray_res.done == 8
    ref = (tmp_path / "inproc" / "results.csv").read_bytes()
    assert (tmp_path / "pool" / "results.csv").read_bytes() == ref
    assert (tmp_path / "ray" / "results.csv").read_bytes() == ref
    rec = sw.store.record(sw.plan[0].run_id)
    assert rec["backend"] == "ray" and ray_local.is_initialized()
    a = SweepStore(tmp_path / "inproc").series(sw.plan[0].run_id)
    b = sw.store.series(sw.plan[0].run_id)
    assert all(np.array_equal(a[k], b[k]) for k in a)


# -- plots -----------------------------------------------------------------------------------


def test_plot_writes_png_and_pdf_per_metric(tmp_path, capsys):
    spec = write_spec(tmp_path, vary={"devices.count": [5, 8], "uav.count": [1, 2]}, seeds=(0, 1), slots=150)
    sweep(spec, tmp_path / "o")
    assert main(["sweep", "plot", str(tmp_path / "o"), "--metric", "ergodic_age,mean_reward"]) == 0
    for m in ("ergodic_age", "mean_reward"):
        assert (tmp_path / "o" / "plots" / f"{m}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (tmp_path / "o" / "plots" / f"{m}.pdf").read_bytes()[:5] == b"%PDF-"
    flat = write_spec(tmp_path, name="flat.toml", vary={}, slots=150)
    sweep(flat, tmp_path / "flat")
    assert main(["sweep", "plot", str(tmp_path / "flat"), "--out", str(tmp_path / "figs")]) == 0
    assert (tmp_path / "figs" / "ergodic_power_w.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["sweep", "plot", str(tmp_path / "o"), "--metric", "speed"]) == 2
    assert "--metric: unknown speed" in capsys.readouterr().err


def test_a_worker_with_other_library_versions_is_refused():
    from analysis.sweep.scheduler import version_mismatch
    from analysis.sweep.store import versions

    mine = versions()
    assert version_mismatch(dict(mine), mine) is None
    other = {**mine, "numpy": "0.0.1"}
    msg = version_mismatch(other, mine)
    assert msg is not None and f"numpy 0.0.1 (driver {mine['numpy']})" in msg and "scipy" not in msg


def test_reopening_under_other_library_versions_is_refused(tmp_path, capsys):
    spec = write_spec(tmp_path, policies=("tdma",), seeds=(0,), vary={})
    sweep(spec, tmp_path / "o")
    man_path = tmp_path / "o" / "manifest.json"
    man = json.loads(man_path.read_text())
    man["versions"]["scipy"] = "0.1"
    man_path.write_text(json.dumps(man))
    assert main(["sweep", spec, "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "was started with other versions (scipy 0.1 ->" in err
    assert main(["sweep", spec, "--out", str(tmp_path / "o"), "--no-progress", "--force"]) == 0
    assert "versions changed (--force)" in capsys.readouterr().err


def test_scenario_file_relative_to_the_spec(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "small.toml").write_text('base = "paper"\n[devices]\ncount = 4\n')
    (tmp_path / "sub" / "spec.toml").write_text(
        'scenario = "small.toml"\npolicies = ["tdma"]\nseeds = [0]\nslots = 50\n[vary]\n"uav.count" = [1, 3]\n'
    )
    runs = expand(load_spec(tmp_path / "sub" / "spec.toml"))
    scs = [load_scenario(tomllib.loads(r.scenario_toml)) for r in runs]
    assert [(s.name, s.devices.count, s.uav.count) for s in scs] == [("small", 4, 1), ("small", 4, 3)]


def test_forced_spec_with_a_new_key_at_its_old_value_keeps_and_relabels_runs(tmp_path, monkeypatch):
    calls = counting_execute(monkeypatch)
    spec = write_spec(tmp_path, policies=("tdma",), seeds=(0,), vary={"devices.count": [5]})
    sweep(spec, tmp_path / "o")
    write_spec(tmp_path, policies=("tdma",), seeds=(0,), vary={"devices.count": [5], "uav.count": [2, 1]})
    assert load_scenario("paper").uav.count == 2  # so uav.count = 2 is the same run as before
    res, _ = sweep(spec, tmp_path / "o", force=True)
    assert (res.skipped, res.done, len(calls)) == (1, 1, 2)
    with open(tmp_path / "o" / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["uav.count"] for r in rows] == ["2", "1"]


@pytest.mark.parametrize("argv, words", [
    (["status", "DIR", "--jobs", "3", "--force", "--backend", "ray"],
     "--jobs 3 --force --backend ray: not an option of `desim-uav sweep status`"),
    (["SPEC", "--out", "OUT", "--metric", "ergodic_age"], "--metric ergodic_age: not an option of `desim-uav sweep run`"),
    (["run", "SPEC", "--out", "OUT", "--metric", "ergodic_age"], "--metric ergodic_age: not an option of `desim-uav sweep run`"),
    (["plot", "DIR", "--retries", "0"], "--retries 0: not an option of `desim-uav sweep plot`"),
])
def test_options_of_another_mode_are_one_line_errors(tmp_path, capsys, argv, words):
    spec = write_spec(tmp_path, policies=("tdma",), seeds=(0,), vary={})
    argv = [{"SPEC": spec, "DIR": str(tmp_path), "OUT": str(tmp_path / "o")}.get(a, a) for a in argv]
    assert main(["sweep", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not (tmp_path / "o").exists()


# -- pandas ---------------------------------------------------------------------------------


def test_load_results_is_results_csv_and_its_per_slot_long_form(tmp_path):
    pd = pytest.importorskip("pandas")
    from analysis import load_results

    spec = write_spec(tmp_path, policies=("random", "tdma"), seeds=(0, 1), slots=120, vary={"uav.count": [1, 2]})
    sweep(spec, tmp_path / "out")
    df = load_results(tmp_path / "out")
    with (tmp_path / "out" / "results.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert isinstance(df, pd.DataFrame) and len(df) == len(rows) == 8
    assert list(df.columns) == list(rows[0])
    assert df["ergodic_age"].tolist() == pytest.approx([float(r["ergodic_age"]) for r in rows])
    assert sorted(df["uav.count"].unique().tolist()) == [1, 2]
    long = load_results(tmp_path / "out", per_slot=True)
    assert len(long) == 8 * 120 and {"run_id", "policy", "seed", "uav.count", "slot", "avg_age"} <= set(long.columns)
    one = long[long["run_id"] == df["run_id"][0]]
    store = SweepStore(tmp_path / "out")
    np.testing.assert_array_equal(one["avg_age"].to_numpy(), store.series(df["run_id"][0])["avg_age"])
    assert one["avg_age"].mean() == pytest.approx(df["ergodic_age"][0])  # the summary is the series' mean
    with pytest.raises(DesimError, match="not a sweep or compare folder"):
        load_results(tmp_path)
    plain = load_results(tmp_path / "out", plain_names=True)
    assert len(plain.query("uav_count == 2")) == 4 and "uav.count" not in plain.columns


def test_load_results_reads_a_compare_folder(tmp_path):
    """One row per policy and replication, the replications' own numbers (compare.json), seeds paired."""
    pytest.importorskip("pandas")
    import json

    from analysis import load_results
    from desim_cli.main import main

    out = tmp_path / "cmp"
    assert main(["compare", "-s", "paper", "--policies", "random,greedy", "-n", "100", "-r", "3", "--no-progress",
                 "--json", "--out", str(out)]) == 0
    df = load_results(out)
    doc = json.loads((out / "compare.json").read_text())
    assert len(df) == 6 and df["policy"].tolist() == ["random"] * 3 + ["greedy"] * 3
    assert df["seed"].tolist() == [0, 1, 2, 0, 1, 2] and df["predictor"].tolist()[3] == "fa"
    greedy = df[df["policy"] == "greedy"]
    assert greedy["ergodic_age"].mean() == pytest.approx(doc[1]["ergodic_age"])
    with pytest.raises(DesimError, match="keeps no per-slot series"):
        load_results(out, per_slot=True)


def test_a_stable_baselines3_model_in_a_sweep(tmp_path):
    sb3 = pytest.importorskip("stable_baselines3")
    from desim_uav.envs import UavAoIEnv

    env = UavAoIEnv(scenario="paper", predictor="fa", horizon=40)
    from policies.sb3 import save

    save(sb3.DQN("MlpPolicy", env, learning_starts=30, buffer_size=500, seed=0, verbose=0).learn(100), tmp_path / "m.zip", env)
    spec = write_spec(tmp_path, policies=("random", "sb3:m.zip@fa"), seeds=(0,), slots=80, vary={})
    res, sw = sweep(spec, tmp_path / "out")
    assert (res.done, res.failed) == (2, 0)
    rows = list(csv.DictReader((tmp_path / "out" / "results.csv").open()))
    assert [r["predictor"] for r in rows] == ["stationary", "fa"]
    bad = write_spec(tmp_path, name="bad.toml", policies=("sb3:missing.zip",), seeds=(0,), slots=80, vary={})
    with pytest.raises(DesimError, match="missing.zip' does not exist"):
        sweep(bad, tmp_path / "out2")
