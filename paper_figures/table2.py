"""Table II: the FA and the LSTM as traffic predictors, measured here (time, memory, confusion matrix, accuracy, MSE).

One trace of ``table2_slots`` slots is drawn from the profile scenario's
traffic model (D = 10); the LSTM trains on the first ``lstm_train_slots`` and
every predictor is scored on the rest (the same split for all). Each predictor
runs in a fresh child process (:mod:`paper_figures.predictor_probe`), so its
peak memory, Linux ``VmHWM`` of that process, is its own; the memory above the
process's imports (Python, numpy, and torch for the LSTM) is given beside it.
The exact Bayesian filter (``bayes``) is a third column: the best any
predictor can do with the model known.

* time: the FA needs no training when the model is known; its time is the
  forward pass over the whole trace. The LSTM's is its training time. One LSTM
  serves all D devices, so "per device" divides by D.
* DQN test time per episode: the median wall time of one ``horizon``-slot
  episode of Fig. 8's trained FA-DRL / LSTM-DRL / Bayes-DRL agents (world built
  once, after one untimed warm-up episode, which trains the online LSTM).
* confusion matrix per 100 instants: rows actual (active, silent), columns
  predicted (active, silent), decisions prob > 0.5, as in the paper.

* the MSE under both readings of "the true activation probabilities"
  (docs/MODEL.md#mse-reference): against P(w_d(t) = 1 | S(t-1)), eq. (activation_t_1)
  at the true previous state (the reading under which the paper's 0.5 % holds),
  and against P(w_d(t) = 1 | S(t)), eq. (activation_Prop) at the true state.

A second table sets the traffic regimes side by side (:data:`REGIMES`): the
slow events of ``paper-slow``, ``paper``, ``paper`` with the BS seeing only the
devices it serves (``observation.history = "served"``, a random-walk schedule
of U = 2 devices per slot), and ``paper`` with deterministic holding times
(``scenarios/paper_deterministic.toml``: every period lasts exactly 1/eps slots,
cycles of 41, 36 and 45 slots; non-Markov traffic the FA and the exact filter
still model as Markov, while the LSTM learns it from data).

Writes table2.csv, table2.md, table2_regimes.csv, table2_regimes.md and table2_summary.json.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from desim_uav.errors import DesimError
from desim_uav.scenario import load_scenario
from paper_figures import agent_cache, fig8, runner, writers
from paper_figures.profiles import Profile
from paper_figures.runner import Progress
from paper_figures.style import fmt

PREDICTORS = ("fa", "lstm", "bayes")
PAPER = {
    "training time per device (s)": ("6", "150"),
    "DQN time per test episode (s)": ("0.015", "0.2"),
    "memory per device (MB)": ("190", "1200"),
    "confusion matrix per 100 instants": ("—", "(48 2; 4 46)"),
    "overall accuracy": ("—", "94 %"),
    "MSE vs P(w(t) | S(t-1))": ("0.16 %", "—"),
}
#: (label, scenario, overrides) of the regimes table
REGIMES = (
    ("slow events (paper-slow)", "paper-slow", {}),
    ("paper", "paper", {}),
    ("paper, BS sees served devices only", "paper", {"observation.history": "served"}),
    ("paper, deterministic holding", str(Path(__file__).resolve().parents[1] / "scenarios" / "paper_deterministic.toml"),
     {}),
)


def probe(profile: Profile, predictor: str, out_dir: Path, scenario: str | None = None,
          overrides: dict | None = None) -> dict:
    """The child process's measurements, cached in OUT/evals (a rerun reads them back).

    ``scenario`` defaults to the profile's; ``overrides`` (dotted keys) derive a regime from it.
    """
    scenario = profile.scenario if scenario is None else scenario
    spec = {"predictor": predictor, "scenario": scenario, "overrides": overrides or {},
            "slots": profile.table2_slots, "train_slots": min(profile.lstm_train_slots, profile.table2_slots // 2),
            "seed": profile.eval_seed, "lstm_seed": profile.seed, "max_epochs": profile.lstm_max_epochs}
    resolved = load_scenario(scenario).override(overrides or {})
    key = hashlib.sha256(json.dumps({**spec, "scenario": agent_cache.digest(resolved)}, sort_keys=True).encode())
    cached = out_dir / "evals" / f"table2_{predictor}_{key.hexdigest()[:10]}.json"
    if cached.exists():
        return json.loads(cached.read_text())
    res = subprocess.run([sys.executable, "-m", "paper_figures.predictor_probe", json.dumps(spec)],
                         capture_output=True, text=True, timeout=3600)
    if res.returncode != 0:
        tail = (res.stderr.strip().splitlines() or ["no output"])[-1]
        raise DesimError(f"table2: the {predictor} probe failed: {tail}")
    out = json.loads(res.stdout)
    writers.write_json(cached, out)
    return out


def dqn_test_seconds(profile: Profile, run_dir: Path) -> float:
    """Median wall time of one ``horizon``-slot test episode of a trained agent."""
    from desim_uav.simulation import simulate
    from desim_uav.world import build_world
    from policies import make_policy

    pol = make_policy(str(run_dir))
    sc = agent_cache.scenario_for(profile)
    simulate(build_world(sc, profile.eval_seed), pol, profile.horizon, predictor=pol.predictor)  # warm-up
    times = []
    for i in range(profile.dqn_test_episodes):
        world = build_world(sc, profile.eval_seed + i)
        t0 = time.perf_counter()
        simulate(world, pol, profile.horizon, predictor=pol.predictor)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def per100(confusion) -> str:
    c = np.asarray(confusion, dtype=float)
    c = 100 * c / c.sum()
    return f"({c[0, 0]:.1f} {c[0, 1]:.1f}; {c[1, 0]:.1f} {c[1, 1]:.1f})"


def run(profile: Profile, out_dir: Path, progress: Progress | None = None) -> list[Path]:
    """Table II: FA vs LSTM time, memory, confusion matrix, accuracy and MSE."""
    out_dir = Path(out_dir)
    runs = fig8.agents(profile, out_dir, progress)
    kp = {}
    for i, p in enumerate(PREDICTORS):
        runner.report(progress, "table2: predictors in child processes", i, len(PREDICTORS))
        kp[p] = probe(profile, p, out_dir)
    runner.report(progress, "table2: predictors in child processes", len(PREDICTORS), len(PREDICTORS))
    test: dict[str, float | None] = {}
    for i, p in enumerate(PREDICTORS):
        runner.report(progress, "table2: DQN test episodes", i, len(PREDICTORS))
        test[p] = dqn_test_seconds(profile, runs[p][0]) if p in runs else None  # the first training seed; smoke has no LSTM-DRL
    d = kp["fa"]["devices"]
    work = {"fa": kp["fa"]["predict_seconds"], "bayes": kp["bayes"]["predict_seconds"], "lstm": kp["lstm"]["train_seconds"]}
    ours = {
        "training time per device (s)": {p: fmt(work[p] / d, 3) for p in PREDICTORS},
        "time, all devices (s)": {p: fmt(work[p], 3) for p in PREDICTORS},
        "DQN time per test episode (s)": {p: fmt(test[p], 3) for p in PREDICTORS},
        "memory per device (MB)": {p: f"{kp[p]['peak_rss_mb']:.0f} (all {d} devices)" for p in PREDICTORS},
        "memory above imports (MB)": {p: f"{kp[p]['peak_rss_mb'] - kp[p]['peak_rss_after_imports_mb']:.0f}" for p in PREDICTORS},
        "confusion matrix per 100 instants": {p: per100(kp[p]["confusion"]) for p in PREDICTORS},
        "overall accuracy": {p: f"{100 * kp[p]['accuracy']:.2f} %" for p in PREDICTORS},
        "MSE vs P(w(t) | S(t-1))": {p: f"{100 * kp[p]['mse_vs_previous_state']:.3f} %" for p in PREDICTORS},
        "MSE vs P(w(t) | S(t))": {p: f"{100 * kp[p]['mse_vs_current_state']:.3f} %" for p in PREDICTORS},
        "precision / recall, active": {p: f"{100 * kp[p]['active']['precision']:.1f} % / {100 * kp[p]['active']['recall']:.1f} %"
                                       for p in PREDICTORS},
    }
    header = ["quantity", "FA (paper)", "LSTM (paper)", "FA (ours)", "LSTM (ours)", "exact filter (ours)"]
    rows = [[q, *PAPER.get(q, ("—", "—")), v["fa"], v["lstm"], v["bayes"]] for q, v in ours.items()]
    n_train = kp["lstm"]["train_slots"]
    note = (f"Profile {profile.name}: one {profile.table2_slots}-slot trace of the {profile.scenario} traffic (seed "
            f"{profile.eval_seed}), D = {d}; the LSTM trains on slots 0..{n_train - 1} ({kp['lstm'].get('epochs')} epochs), "
            f"all are scored on slots {n_train}..{profile.table2_slots - 1}. Memory: peak resident set (VmHWM) of a child "
            "process running only that predictor, for all devices at once. DQN test episodes: "
            f"{profile.horizon} slots, median of {profile.dqn_test_episodes}. Our hardware: 2 CPU cores; the paper's: a V100 GPU.")
    written = [writers.write_rows(out_dir / "table2.csv", header, rows),
               writers.write_markdown(out_dir / "table2.md", header, rows, note)]
    regimes = regime_probes(profile, out_dir, kp, progress)
    written += regime_table(profile, out_dir, regimes)
    written.append(writers.write_json(out_dir / "table2_summary.json", {
        "profile": profile.name, "probes": kp, "dqn_test_seconds": test, "horizon": profile.horizon,
        "dqn_test_episodes": profile.dqn_test_episodes, "paper": PAPER, "regimes": regimes}))
    return written


def regime_probes(profile: Profile, out_dir: Path, done: dict, progress: Progress | None = None) -> dict:
    """{regime label: {predictor: probe}} for :data:`REGIMES` (the profile's own probes are reused)."""
    out: dict = {}
    jobs = [(r, p) for r in REGIMES for p in PREDICTORS]
    for i, ((label, scenario, over), p) in enumerate(jobs):
        runner.report(progress, "table2: traffic regimes", i, len(jobs))
        if scenario == profile.scenario and not over:
            out.setdefault(label, {})[p] = done[p]
        else:
            out.setdefault(label, {})[p] = probe(profile, p, out_dir, scenario, over)
    runner.report(progress, "table2: traffic regimes", len(jobs), len(jobs))
    return out


def regime_table(profile: Profile, out_dir: Path, regimes: dict) -> list[Path]:
    """table2_regimes.{csv,md}: one row per regime and predictor."""
    names = {"fa": "FA", "bayes": "exact filter", "lstm": "LSTM"}
    header = ["regime", "predictor", "accuracy", "MSE vs P(w(t) | S(t-1))", "MSE vs P(w(t) | S(t))",
              "confusion per 100 (TP FN; FP TN)", "LSTM training (s)", "LSTM epochs"]
    rows = []
    for label, probes in regimes.items():
        for p in ("fa", "bayes", "lstm"):
            v = probes[p]
            rows.append([label, names[p], f"{100 * v['accuracy']:.2f} %", f"{100 * v['mse_vs_previous_state']:.3f} %",
                         f"{100 * v['mse_vs_current_state']:.3f} %", per100(v["confusion"]),
                         fmt(v["train_seconds"], 3) if p == "lstm" else "—", str(v.get("epochs", "—"))])
    n_train = min(profile.lstm_train_slots, profile.table2_slots // 2)
    note = (f"Profile {profile.name}: for each regime one {profile.table2_slots}-slot trace (seed {profile.eval_seed}); "
            f"the LSTM trains on slots 0..{n_train - 1} of fully observed traffic, all are scored on the rest. "
            "Served only: the BS sees the 2 devices a random-walk schedule serves per slot; the LSTM is fed its "
            "own belief for the others. Deterministic holding (scenarios/paper_deterministic.toml): on periods "
            "last exactly 1/eps_off slots and off periods 1/eps_on; the FA and the exact filter keep their Markov model, so 'exact filter' is then "
            "the Markov filter, not the optimum, and the MSE vs P(w(t) | S(t-1)) uses the Markov formula.")
    return [writers.write_rows(out_dir / "table2_regimes.csv", header, rows),
            writers.write_markdown(out_dir / "table2_regimes.md", header, rows, note)]


if __name__ == "__main__":
    raise SystemExit(runner.script_main("table2", run))
