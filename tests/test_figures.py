"""The paper_figures scripts at the smoke profile: every file, its columns, caching, and data that must hold."""

from __future__ import annotations

import csv
import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from desim_cli.main import main
from paper_figures import FIGURES, run_all
from paper_figures.fig4a import first_slot_below
from paper_figures.profiles import PAPER, QUICK, SMOKE, agents_needed, estimate_seconds
from paper_figures.table3 import block_means, checkpoints

EXPECTED = {
    "fig4a": ["fig4a.png", "fig4a.pdf", "fig4a_mse.csv", "fig4a_lstm.csv", "fig4a_summary.json"],
    "fig4b": ["fig4b.png", "fig4b.pdf", "fig4b.npz", "fig4b_summary.json"],
    "fig8": [f"fig8{p}.{e}" for p in "abc" for e in ("png", "pdf", "csv")] + ["fig8_ergodic.csv", "fig8_summary.json"],
    "fig9": ["fig9a.png", "fig9a.pdf", "fig9b.png", "fig9b.pdf", "fig9c.png", "fig9c.pdf", "fig9.csv",
             "fig9_summary.json"],
    "table2": ["table2.csv", "table2.md", "table2_regimes.csv", "table2_regimes.md", "table2_summary.json"],
    "table3": ["table3.csv", "table3.md", "table3.png", "table3.pdf", "table3_summary.json"],
}
SMOKE_POLICIES = ["RW", "TDMA", "greedy-AoI (FA)", "greedy-genie", "FA-DRL", "LSTM-DRL", "genie-DRL", "Bayes-DRL"]


def read_csv(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def columns(path) -> dict[str, np.ndarray]:
    header, rows = read_csv(path)
    return {h: np.array([float(r[i]) for r in rows]) for i, h in enumerate(header)}


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    written = run_all(SMOKE, out)
    # the timings of this one sitting (later tests rerun scripts into the same folder)
    shutil.copy(out / "timings.json", out.parent / f"{out.name}-timings.json")
    return out, written


@pytest.mark.xdist_group("figures-smoke")
@pytest.mark.slow
def test_every_figure_writes_its_files(smoke):
    out, written = smoke
    assert list(written) == list(FIGURES)
    for name, files in EXPECTED.items():
        names = {p.name for p in written[name]}
        assert set(files) <= names, (name, set(files) - names)
        for f in files:
            assert (out / f).stat().st_size > 0, f
    import matplotlib.image

    for png in out.glob("*.png"):
        img = matplotlib.image.imread(png)
        assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
        assert png.stat().st_size < 400_000


@pytest.mark.xdist_group("figures-smoke")
@pytest.mark.slow
def test_csv_columns_and_finite_values(smoke):
    out, _ = smoke
    for panel in "abc":
        c = columns(out / f"fig8{panel}.csv")
        assert c["slot"].tolist() == list(range(1, SMOKE.eval_slots + 1))
        for p in SMOKE_POLICIES:
            for suffix in ("", " lo", " hi"):
                assert np.all(np.isfinite(c[p + suffix])), (panel, p)
            assert np.all(c[p + " lo"] <= c[p] + 1e-12) and np.all(c[p] <= c[p + " hi"] + 1e-12)
    header, rows = read_csv(out / "fig9.csv")
    assert header[:5] == ["zeta1", "zeta2", "predictor", "ergodic_age", "ergodic_age ci95"]
    assert header[-1] == "pareto"
    # one row per setting and predictor, then the four baselines (RW, TDMA, greedy-AoI (FA), greedy-genie)
    assert len(rows) == len(SMOKE.zeta_grid) * len(SMOKE.fig9_predictors) + 4
    assert [r[2] for r in rows[-4:]] == ["RW", "TDMA", "greedy-AoI (FA)", "greedy-genie"]
    assert all(np.isfinite(float(v)) for r in rows for v in r[3:-1])
    # the pareto column: no efficient row is dominated in (A_e, P_e, R_c), every dominated row is
    costs = np.array([[float(r[3]), float(r[5]), float(r[7])] for r in rows])
    for i, r in enumerate(rows):
        dominated = any(np.all(costs[j] <= costs[i]) and np.any(costs[j] < costs[i]) for j in range(len(rows)))
        assert r[-1] == str(not dominated), r
    t3 = columns(out / "table3.csv")
    assert t3["episode"].tolist() == checkpoints(SMOKE.train_episodes, SMOKE.table3_rows)
    assert set(t3) == {"episode", "FA-DRL", "LSTM-DRL", "genie-DRL", "Bayes-DRL"}
    assert all(np.all(np.isfinite(t3[k])) and np.all(t3[k] < 0) for k in t3 if k != "episode")
    mse = columns(out / "fig4a_mse.csv")
    assert {"slot", "prior vs S(t) D=7", "prior vs S(t) D=10"} <= set(mse)
    for d in (7, 10):
        assert np.isnan(mse[f"fa vs S(t-1) D={d}"][0]) and np.all(np.isfinite(mse[f"fa vs S(t-1) D={d}"][1:]))
        assert np.all(np.isfinite(mse[f"fa vs S(t) D={d}"]))
    lstm = columns(out / "fig4a_lstm.csv")
    assert list(lstm) == ["epoch", "train_loss", "val_loss"] and np.all(lstm["val_loss"] > 0)


@pytest.mark.xdist_group("figures-smoke")
@pytest.mark.slow
def test_tables_markdown_rows(smoke):
    out, _ = smoke
    t2 = (out / "table2.md").read_text().splitlines()
    assert t2[0].startswith("| quantity | FA (paper) | LSTM (paper) | FA (ours) | LSTM (ours)")
    for q in ("training time per device", "DQN time per test episode", "memory per device", "confusion matrix",
              "overall accuracy", "MSE vs P(w(t) | S(t-1))", "MSE vs P(w(t) | S(t))"):
        assert sum(line.startswith(f"| {q.replace('|', chr(92) + '|')}") for line in t2) == 1, q
    assert all(line.count(" | ") == 5 for line in t2 if line.startswith("| ")), "a cell's '|' split a row"
    regimes = [line for line in (out / "table2_regimes.md").read_text().splitlines() if line.startswith("| ")]
    assert len(regimes) == 2 + 4 * 3  # header, rule, four regimes x (FA, exact filter, LSTM)
    assert sum("deterministic holding" in line for line in regimes) == 3
    t3 = [line for line in (out / "table3.md").read_text().splitlines() if line.startswith("| ")]
    assert len(t3) == 2 + len(checkpoints(SMOKE.train_episodes, SMOKE.table3_rows))  # header, rule, rows


@pytest.mark.xdist_group("figures-smoke")
@pytest.mark.slow
def test_figure_data_holds_what_it_must(smoke):
    out, _ = smoke
    # 8b, 8c: accumulative curves never decrease; the genie never wastes a resource
    for panel in "bc":
        c = columns(out / f"fig8{panel}.csv")
        for p in SMOKE_POLICIES:
            assert np.all(np.diff(c[p]) >= -1e-9), (panel, p)
    assert np.all(columns(out / "fig8b.csv")["greedy-genie"] == 0)
    # 8a is the running mean of A-bar(t): at T it is the ergodic age of fig8_ergodic.csv
    a = columns(out / "fig8a.csv")
    header, rows = read_csv(out / "fig8_ergodic.csv")
    erg = {r[0]: float(r[header.index("ergodic_age")]) for r in rows}
    for p in SMOKE_POLICIES:
        assert a[p][-1] == pytest.approx(erg[p], rel=1e-6)
    # 4a: at t = 0 the FA predicts the stationary law (the prior); later it is far below it, and the
    # previous-state reading (no unforeseeable flips) is below the current-state one
    m = columns(out / "fig4a_mse.csv")
    for d in (7, 10):
        assert m[f"fa vs S(t) D={d}"][0] == pytest.approx(m[f"prior vs S(t) D={d}"][0], rel=1e-9)
        assert m[f"fa vs S(t) D={d}"][12:].mean() < 0.25 * m[f"prior vs S(t) D={d}"][12:].mean()
        assert m[f"fa vs S(t-1) D={d}"][12:].mean() < m[f"fa vs S(t) D={d}"][12:].mean()


@pytest.mark.xdist_group("figures-smoke")
@pytest.mark.slow
def test_rerun_reuses_agents_and_evaluations(smoke, capsys):
    out, _ = smoke
    stamps = {p: p.stat().st_mtime_ns for p in list(out.glob("agents/*/checkpoint.pt")) + list(out.glob("evals/*"))}
    assert len([p for p in stamps if p.name == "checkpoint.pt"]) >= len(SMOKE.drl_predictors) + 1
    before = (out / "fig8a.csv").read_bytes()
    assert main(["figures", "--profile", "smoke", "--out", str(out), "--only", "table3,fig8", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "fig8\t" in printed and "table3\t" in printed and "fig4a" not in printed
    after = {p: p.stat().st_mtime_ns for p in stamps}
    assert after == stamps  # nothing retrained, nothing re-evaluated
    assert (out / "fig8a.csv").read_bytes() == before


def test_scenario_option_replaces_the_profiles(tmp_path, capsys):

    assert main(["figures", "--profile", "smoke", "--scenario", "paper-slow", "--out", str(tmp_path),
                 "--only", "fig8", "--no-progress"]) == 0
    assert json.loads((tmp_path / "fig8_summary.json").read_text())["scenario"] == "paper-slow"


@pytest.mark.xdist_group("figures-smoke")
@pytest.mark.slow
def test_a_script_runs_alone(smoke):
    out, _ = smoke
    res = subprocess.run([sys.executable, "-m", "paper_figures.table3", "--profile", "smoke", "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert str(out / "table3.md") in res.stdout.splitlines()


@pytest.mark.parametrize("argv, words", [
    (["--only", "fig8,fig99"], "--only: unknown figure 'fig99'; choose from"),
    (["--profile", "huge"], "invalid choice: 'huge'"),
    (["--only", ","], "argument --only: expected comma-separated figure names"),
    (["--out", "/proc/forbidden/figs"], "--out /proc/forbidden/figs: cannot create it"),
    (["--scenario", "no-such-preset"], "no-such-preset"),
])
def test_bad_arguments_exit_2_with_one_line(tmp_path, argv, words):
    res = subprocess.run([sys.executable, "-m", "desim_cli.main", "figures", "--out", str(tmp_path), *argv],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert words in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "Traceback" not in res.stderr and not any(tmp_path.iterdir())


def test_table3_checkpoints_and_blocks():
    assert checkpoints(10_000, 6) == [1, 2000, 4000, 6000, 8000, 10_000]
    assert checkpoints(3, 6) == [1, 2, 3]
    r = np.array([-10.0, -8.0, -6.0, -4.0, -2.0])
    assert block_means(r, [1, 3, 5]) == [-10.0, -7.0, -3.0]


def test_first_slot_below():
    assert first_slot_below(np.array([0.3, 0.01, 0.001, 0.02, 0.001, 0.0]), 0.005) == 4
    assert first_slot_below(np.array([0.001, 0.002]), 0.005) == 0
    assert first_slot_below(np.array([0.001, 0.2]), 0.005) is None
    assert first_slot_below(np.array([np.nan, 0.001, 0.002]), 0.005) == 1  # an unscored slot is not below


@pytest.mark.xdist_group("figures-smoke")
@pytest.mark.slow
def test_the_estimate_counts_the_agents_and_steps_a_run_trains(smoke):
    """estimate_seconds (the --help estimate) sums agents_needed x train_steps: both as a smoke run trains them."""

    out, _ = smoke
    trained = [p for p in (out / "agents").iterdir() if p.is_dir()]
    assert len(trained) == sum(agents_needed(SMOKE).values())
    by_predictor = {}
    for run in trained:
        cfg = json.loads((run / "config.json").read_text())
        assert cfg["total_timesteps"] == SMOKE.train_steps(2) and cfg["horizon"] == SMOKE.horizon
        by_predictor[cfg["predictor"]] = by_predictor.get(cfg["predictor"], 0) + 1
    assert by_predictor == {k: v for k, v in agents_needed(SMOKE).items() if v}
    assert estimate_seconds(SMOKE) < estimate_seconds(QUICK) < estimate_seconds(PAPER)


@pytest.mark.xdist_group("figures-smoke")
@pytest.mark.slow
def test_report_reads_the_summaries_and_copies_small_images(smoke, tmp_path):
    from paper_figures.report import IMAGES, copy_images, lines

    out, _ = smoke
    text = "\n".join(lines(out))
    for key in ("fig4a D=10", "fig8 RW: A_e", "fig9 FA-DRL (0, 0)", "table3 FA-DRL", "table2 lstm: accuracy",
                "wall time: "):
        assert key in text, key
    copied = copy_images(out, tmp_path)
    assert [p.stem for p in copied] == list(IMAGES)
    assert all(0 < p.stat().st_size < 150_000 for p in copied)


@pytest.mark.xdist_group("figures-smoke")
@pytest.mark.slow
def test_the_claims_are_judged_on_the_smoke_summaries(smoke):
    """Smoke's numbers mean nothing, so this holds the machinery: every claim reaches a verdict from what the
    summaries carry, n/a exactly where smoke lacks the data (Fig. 9's settings with zeta1 = 100 or zeta2 = 1000)."""
    from paper_figures.claims import CLAIMS, FAILS, HOLDS, NA, check_failures, judge_all
    from paper_figures.report import load

    out, _ = smoke
    rows = judge_all(load(out))
    assert [r.claim.key for r in rows] == [c.key for c in CLAIMS]
    grid = {(float(a), float(b)) for a, b in SMOKE.zeta_grid}
    for r in rows:
        v = r.verdict
        assert v.verdict in (HOLDS, FAILS, NA) and v.reason, r.claim.key
        if v.verdict == NA:  # only Fig. 9's settings smoke does not train
            assert r.claim.figure.startswith("Fig. 9") and v.reason.startswith("not in the run: "), (r.claim.key, v)
            missing = {(float(a), float(b)) for a, b in re.findall(r"\((\d+), (\d+)\)", v.reason)}
            assert missing and not missing & grid, (r.claim.key, v.reason)
        else:
            assert v.ours != "—", r.claim.key
        if r.claim.figure.startswith(("Fig. 8", "Fig. 9")) and v.verdict != NA:  # the unit: smoke's training seeds
            assert "(2 training seeds (0, 1))" in v.reason, (r.claim.key, v.reason)
    assert any(r.verdict.verdict != NA for r in rows if r.claim.key.startswith("fig9."))
    bad = check_failures(rows)
    res = subprocess.run([sys.executable, "-m", "desim_cli.main", "figures", "--check", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == (1 if bad else 0), res.stderr
    table = [line for line in res.stdout.splitlines() if line.startswith("| ")]
    assert len(table) == 2 + len(CLAIMS)
    assert all(f"FAILED: {r.claim.key}" in res.stdout or f"; {r.claim.key}" in res.stdout for r in bad)


@pytest.mark.xdist_group("figures-smoke")
@pytest.mark.slow
def test_the_run_records_each_scripts_wall_time(smoke):
    from paper_figures import timings

    out, _ = smoke
    entries = json.loads((out.parent / f"{out.name}-timings.json").read_text())
    assert entries.keys() == timings.load(out).keys() >= set(FIGURES)
    assert all(e["profile"] == "smoke" and e["finished"] >= e["started"] and e["wall_s"] >= 0 for e in entries.values())
    wall, procs, sittings = timings.wall_time(entries)
    assert sittings == 1 and procs[0][0] == ["agents", *FIGURES]  # every agent trained first, then the scripts
    assert wall == pytest.approx(max(e["finished"] for e in entries.values()) - min(e["started"] for e in entries.values()))


def test_wall_time_of_two_processes_and_of_several_sittings():
    from paper_figures.timings import wall_time

    def e(start, end, pid):
        return {"started": start, "finished": end, "wall_s": end - start, "pid": pid}

    two = {"fig9": e(0, 900, 2), "fig8": e(1, 400, 1), "table3": e(400, 410, 1), "fig4a": e(410, 1000, 1)}
    assert wall_time(two) == (1000, [(["fig8", "table3", "fig4a"], 999), (["fig9"], 900)], 1)
    apart = {"fig8": e(0, 400, 1), "fig9": e(5000, 5100, 2)}  # a rerun of one script long after
    assert wall_time(apart)[0] == 500 and wall_time(apart)[2] == 2


def test_the_figures_train_their_agents_through_the_sweeps_scheduler(tmp_path):
    """The figures' agents are the sweep's: one AgentStore, one scheduler; a pool trains the same bytes."""
    from analysis.sweep.backends import make_backend
    from paper_figures import agent_cache, agent_specs

    specs = [s for s in agent_specs(SMOKE, ["fig8"]) if s.predictor in ("fa", "genie")]
    assert len(specs) == 2 * len(SMOKE.train_seeds)
    assert {s.train_seed for s in specs} == set(SMOKE.train_seeds)
    agent_cache.train_all(specs, tmp_path / "one")
    agent_cache.train_all(specs, tmp_path / "pool", make_backend("local", 2))
    one, pool = agent_cache.store(tmp_path / "one"), agent_cache.store(tmp_path / "pool")
    for s in specs:
        assert one.is_trained(s.agent_id) and pool.is_trained(s.agent_id)
        for name in ("policy.pt", "best.pt", "eval.csv"):
            assert (one.dir(s.agent_id) / name).read_bytes() == (pool.dir(s.agent_id) / name).read_bytes(), name
    # a second call finds them trained and trains nothing
    before = {p: p.stat().st_mtime_ns for p in (tmp_path / "one").rglob("*.pt")}
    agent_cache.train_all(specs, tmp_path / "one")
    assert before == {p: p.stat().st_mtime_ns for p in (tmp_path / "one").rglob("*.pt")}


def test_evaluations_run_ahead_through_the_scheduler_equal_the_in_process_ones(tmp_path):
    """run_ahead (one replication per task, on a pool, with the agent's training) caches exactly what
    eval_cache.evaluate computes in the script's process, for a baseline and a trained agent."""
    from analysis.sweep.backends import make_backend
    from paper_figures import agent_cache, eval_cache

    sc = agent_cache.scenario_for(SMOKE)
    spec = agent_cache.spec(SMOKE, sc, "fa", SMOKE.train_seeds[0])
    results = {}
    for name, backend in (("here", None), ("pool", make_backend("local", 2))):
        out = tmp_path / name
        folder = agent_cache.store(out).dir(spec.agent_id)
        reqs = [eval_cache.request(sc, "greedy@fa", 150, 1000, 2, "greedy@fa"),
                eval_cache.request(sc, str(folder), 150, 1000, 2, folder.name, spec.agent_id)]
        if backend is None:  # the scripts' way: train, then evaluate in this process
            agent_cache.train_all([spec], out)
            results[name] = [eval_cache.evaluate(out, sc, q.policy, q.slots, q.seed, q.replications, key=q.key)
                             for q in reqs]
        else:
            eval_cache.run_ahead([spec], reqs, out, backend)
            assert len(list((out / "evals").glob("*.npz"))) == 2
            results[name] = [eval_cache.evaluate(out, sc, q.policy, q.slots, q.seed, q.replications, key=q.key)
                             for q in reqs]  # now read from the cache
    for a, b in zip(results["here"], results["pool"], strict=True):
        assert {k: v for k, v in a.items() if k not in ("policy", "_curves")} == \
               {k: v for k, v in b.items() if k not in ("policy", "_curves")}
        assert a["_curves"].keys() == b["_curves"].keys()
        assert all(np.array_equal(a["_curves"][k], b["_curves"][k]) for k in a["_curves"])


def test_learner_option_trains_every_drl_agent_as_a_team(tmp_path):
    """``--learner vdn``: Fig. 4b's agent is a drl-vdn agent (its config says so, its policy acts with every UAV at
    once), and the summary says which learner made it."""
    from policies.dqn.agent import DqnPolicy

    assert main(["figures", "--profile", "smoke", "--learner", "vdn", "--out", str(tmp_path), "--only", "fig4b",
                 "--no-progress"]) == 0
    assert json.loads((tmp_path / "fig4b_summary.json").read_text())["learner"] == "vdn"
    agents = list((tmp_path / "agents").iterdir())
    assert agents and all(json.loads((a / "config.json").read_text())["learner"] == "vdn" for a in agents)
    assert all(DqnPolicy.load(a).simultaneous for a in agents)
