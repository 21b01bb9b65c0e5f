"""Sweeps with learned policies: drl@P agents trained per point and training seed, resumable, on every backend."""

from __future__ import annotations

import contextlib
import csv
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from analysis.sweep import SweepStore, expand, load_spec, open_sweep
from analysis.sweep.scheduler import PAUSE_ENV, SEGMENT_ENV
from analysis.sweep.spec import agents_of, parse_spec
from desim_cli.main import main
from desim_uav.atomic import is_temporary
from desim_uav.errors import ScenarioError

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "scenarios" / "sweep_learned.toml"
#: a small learned study: 2 UAV counts x 2 training seeds = 4 agents of 600 steps, checkpoints every 150
TRAIN = ("[train]\nsteps = 600\nseeds = [0, 1]\nupdate.learning_starts = 100\neval.every = 300\neval.slots = 100\n"
         "checkpoints = 4\n")


def spec_text(policies=("random", "drl@fa"), seeds=(0, 1), slots=200, vary='"uav.count" = [1, 2]', train=TRAIN) -> str:
    return (f'scenario = "paper"\npolicies = {json.dumps(list(policies))}\nseeds = {list(seeds)}\nslots = {slots}\n'
            f"{train}\n[vary]\n{vary}\n")


def write(tmp_path: Path, name="spec.toml", **kw) -> str:
    p = tmp_path / name
    p.write_text(spec_text(**kw))
    return str(p)


def sweep(spec: str, out: Path, **kw):
    sw, _ = open_sweep(spec, str(out), **kw)
    return sw.run(), sw


# -- the spec and the plan --------------------------------------------------------------------


def test_the_plan_has_one_agent_per_point_and_training_seed(tmp_path):
    spec = load_spec(write(tmp_path))
    plan = expand(spec)
    agents = agents_of(plan)
    assert len(agents) == 4 and len(plan) == 2 * 2 + 2 * 2 * 2  # random: 2 points x 2 seeds; drl: x 2 training seeds
    assert {(dict(a.vary)["uav.count"], a.train_seed) for a in agents.values()} == {(1, 0), (1, 1), (2, 0), (2, 1)}
    assert all(a.config["total_timesteps"] == 600 and a.config["seed"] == a.train_seed for a in agents.values())
    held_out = {"every": 300, "episodes": 2, "slots": 100}  # [train]'s dotted keys land in their groups
    assert all(a.config["update"]["learning_starts"] == 100 and a.config["eval"] == held_out for a in agents.values())
    for r in plan:
        if r.policy == "random":
            assert r.agent is None and r.train_seed is None
        else:  # each evaluation seed of each agent is its own run, and the agent trained on the run's scenario
            assert r.agent.scenario_toml == r.scenario_toml and r.agent.predictor == "fa"
    assert len({r.run_id for r in plan}) == len(plan)
    # an agent is the same agent whatever is evaluated: other evaluation seeds, slots or baselines
    other = expand(load_spec(write(tmp_path, "b.toml", policies=("drl@fa", "greedy"), seeds=(5,), slots=300)))
    assert set(agents_of(other)) == set(agents)
    # ... and a spec without learned policies keeps the ids and hash it had before learned policies existed
    plain = load_spec(write(tmp_path, "c.toml", policies=("random",), train=""))
    assert plain.train is None and [r.run_id for r in expand(plain)] == [r.run_id for r in plan if r.policy == "random"]


@pytest.mark.parametrize("train, policies, words", [
    ("[train]\nlearnig_rate = 0.1\n", ("drl@fa",),
     "train.learnig_rate: not a DQN setting (did you mean 'update.learning_rate'?)"),
    ("[train]\nupdate.learnig_rate = 0.1\n", ("drl@fa",),
     "train.update.learnig_rate: not a setting of update (its settings: "),
    ("[train]\nlearning_rate = 0.1\n", ("drl@fa",),
     "train.learning_rate: now update.learning_rate; write --set update.learning_rate=VALUE "
     "(in a sweep's [train]: update.learning_rate = VALUE)"),
    ('[train]\nupdate.learning_rate = "abc"\n', ("drl@fa",), "train.update.learning_rate: expected a number, got 'abc'"),
    ("[train]\nupdate.learning_rate = 2.0\n", ("drl@fa",),
     "train.update.learning_rate: must be < 1 (a step size), got 2.0"),
    ('[train]\neval = "off"\n', ("drl@fa",), "train.eval: expected none (off), or its fields as eval.FIELD=VALUE"),
    ("[train]\nsteps = 0\n", ("drl@fa",), "train.steps: must be >= 1, got 0"),
    ("[train]\nsteps = -5\n", ("drl@fa",), "train.steps: must be >= 1, got -5"),
    ("[train]\nseeds = []\n", ("drl@fa",), "train.seeds: expected a non-empty list of training seeds, got []"),
    ("[train]\nseeds = [1, 1]\n", ("drl@fa",), "train.seeds: [1, 1] repeats a value; list each once"),
    ("[train]\nseed = 3\n", ("drl@fa",), "train.seed: set it as train.seeds"),
    ('[train]\nrecipe = "best"\n', ("drl@fa",), "train.recipe: expected one of table1, tuned, dqfd, got 'best'"),
    ("", ("drl@x",), "policies[0]: unknown predictor 'x'; choose one of"),
    ("", ("drl",), "policies[0]: drl needs a predictor: drl@fa"),
    ("[train]\nsteps = 10\n", ("random",), "train: no drl@P policy in policies uses it"),
    ('[train]\nlearner = "vdn"\n', ("drl@fa",), "train.learner: set by the policy's family (drl, drl-ind, drl-vdn)"),
    ("", ("drl-vdn",), "policies[0]: drl-vdn needs a predictor: drl-vdn@fa"),
    ('[train]\nrecipe = "dqfd"\n', ("drl@fa", "drl-vdn@fa"),
     "train.demo: greedy demonstrations act one UAV after another, the central learner's way; with learner = 'vdn' "
     "set demo = none (for drl-vdn)"),
])
def test_bad_train_settings_are_one_line_errors(tmp_path, capsys, train, policies, words):
    spec = write(tmp_path, policies=policies, train=train)
    assert main(["sweep", spec, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("desim-uav: error: "), err
    assert words in err[0], err
    assert not (tmp_path / "o").exists()


def test_each_learned_family_trains_its_own_learner(tmp_path):
    """drl, drl-ind and drl-vdn at one point and seed are three agents, each with its family's learner; a
    drl-vdn agent trained by the sweep acts with every UAV at once wherever its folder is a policy."""
    spec = load_spec(write(tmp_path, policies=("drl@fa", "drl-ind@fa", "drl-vdn@fa"), seeds=(0,), slots=50,
                           vary='"uav.count" = [2]', train="[train]\nsteps = 300\nupdate.learning_starts = 100\neval = \"none\"\n"))
    agents = agents_of(expand(spec))
    assert sorted((a.policy, a.config["learner"]) for a in agents.values()) == [
        ("drl-ind@fa", "independent"), ("drl-vdn@fa", "vdn"), ("drl@fa", "central")]
    spec = write(tmp_path, "v.toml", policies=("drl-vdn@fa",), seeds=(0,), slots=50, vary='"uav.count" = [2]',
                 train="[train]\nsteps = 300\nupdate.learning_starts = 100\neval = \"none\"\n")
    result, sw = sweep(spec, tmp_path / "out")
    (agent_dir,) = (tmp_path / "out" / "agents").iterdir()
    from policies.dqn.agent import DqnPolicy

    assert DqnPolicy.load(agent_dir).simultaneous
    assert json.loads((agent_dir / "config.json").read_text())["learner"] == "vdn"


def test_a_train_table_switches_a_group_off_with_none(tmp_path):
    """``eval = "none"`` in [train] turns off the recipe's held-out selection, as `train --set eval=none` does."""
    train = '[train]\nsteps = 600\neval = "none"\nupdate.learning_starts = 100\n'
    agents = agents_of(expand(load_spec(write(tmp_path, policies=("drl@fa",), train=train))))
    assert agents and all(a.config["eval"] is None and a.config["update"]["learning_starts"] == 100
                          for a in agents.values())
    tuned = agents_of(expand(load_spec(write(tmp_path, "t.toml", policies=("drl@fa",), train="[train]\nsteps = 600\n"))))
    assert all(a.config["eval"] == {"every": 5_000, "episodes": 2, "slots": 2000} for a in tuned.values())


def test_a_run_folder_on_a_point_of_another_shape_is_refused_naming_the_point(tmp_path):
    from desim_uav.scenario import dump_toml, load_scenario

    run = tmp_path / "agent"  # a trained run folder records its scenario; its shape is U = 2
    run.mkdir()
    (run / "scenario.toml").write_text(dump_toml(load_scenario("paper"), with_docs=False))
    (run / "policy.pt").write_bytes(b"")
    with pytest.raises(ScenarioError) as exc:
        parse_spec({"scenario": "paper", "policies": ["agent"], "seeds": [0], "slots": 10,
                    "vary": {"uav.count": [2, 3]}}, tmp_path)
    assert exc.value.lines() == ["policies[0]: 'agent' was trained with D=10, U=2, but vary point "
                                 "{uav.count = 3} has D=10, U=3; drop it or use drl@P to train an agent per point"]


def test_the_per_device_network_needs_a_fixed_layout_at_every_point(tmp_path):
    with pytest.raises(ScenarioError, match=r"vary point \{sim.fixed_world = false\}.*train\.network\.kind = 'mlp'"):
        parse_spec({"scenario": "paper", "policies": ["drl@fa"], "seeds": [0], "slots": 10,
                    "vary": {"sim.fixed_world": [True, False]}}, tmp_path)


# -- running it ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The small learned study, uninterrupted, in-process."""
    tmp = tmp_path_factory.mktemp("learned")
    spec = write(tmp)
    res, sw = sweep(spec, tmp / "ref")
    return spec, tmp / "ref", res, sw


@pytest.mark.xdist_group("learned-reference")
def test_a_learned_study_trains_each_agent_once_and_labels_its_runs(reference, tmp_path):
    spec, out, res, sw = reference
    assert (res.done, res.failed, res.trained, res.agents, res.train_steps) == (12, 0, 4, 4, 4 * 600)
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    drl = [r for r in rows if r["policy"] == "drl@fa"]
    assert len(drl) == 8 and {r["predictor"] for r in drl} == {"fa"}
    assert {(r["uav.count"], r["train_seed"]) for r in drl} == {("1", "0"), ("1", "1"), ("2", "0"), ("2", "1")}
    assert all(r["train_seed"] == r["agent_id"] == "" for r in rows if r["policy"] == "random")
    store = SweepStore(out)
    for aid, agent in sw.agents.items():  # each agent folder is a `desim-uav train` run folder
        folder = store.agents.dir(aid)
        cfg = json.loads((folder / "config.json").read_text())
        assert cfg["seed"] == agent.train_seed and cfg["predictor"] == "fa"
        assert (folder / "scenario.toml").read_text() == agent.scenario_toml
        assert store.agents.state(aid) == "trained"
    # the same agents serve another spec over the same folder (--force): nothing is trained again
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    more = write(tmp_path, policies=("random", "drl@fa"), seeds=(0, 1, 2))
    forced, _ = open_sweep(more, str(copy), force=True)
    again = forced.run()
    assert (again.trained, again.train_steps, again.done, again.skipped) == (0, 0, 6, 12)


@pytest.mark.xdist_group("learned-reference")
def test_an_agent_folder_acts_as_a_policy_anywhere(reference, capsys):
    """`simulate --policy DIR/agents/<id>` gives the sweep's row for that agent and seed."""
    spec, out, _, sw = reference
    run = next(r for r in sw.plan if r.agent is not None)
    sc = Path(out) / "point.toml"
    sc.write_text(run.scenario_toml)
    assert main(["simulate", "-s", str(sc), "--policy", str(SweepStore(out).agents.dir(run.agent_id)),
                 "--seed", str(run.seed), "--slots", str(run.slots), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    rec = SweepStore(out).record(run.run_id)["summary"]
    assert summary["ergodic_age"] == rec["ergodic_age"] and summary["accumulative_regret"] == rec["accumulative_regret"]


@pytest.mark.xdist_group("learned-reference")
def test_status_counts_agents_and_shows_a_training_in_flight(reference, tmp_path, capsys):
    spec, _, _, _ = reference
    from analysis.sweep.worker import execute

    out = tmp_path / "part"
    sw, _ = open_sweep(spec, str(out))
    agent = sw.to_train[0]  # one stretch of the first agent, as an interrupted sweep leaves it
    res = execute({**agent.task({}), "segment_s": 0.0})
    assert not res["finished"] and 0 < res["step"] < agent.steps
    assert sw.store.agents.write(agent, res, 1, "local") is False
    assert main(["sweep", "status", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    states = {k: len(v) for k, v in doc["agents"].items()}
    assert states == {"trained": 0, "training": 1, "to do": 3}
    (training,) = doc["agents"]["training"]
    assert training["agent_id"] == agent.agent_id and training["step"] == res["step"]
    assert main(["sweep", "status", str(out)]) == 0
    text = capsys.readouterr().out
    assert "agents: 0 trained, 1 training, 3 to do" in text
    assert f"training {agent.agent_id} drl@fa train_seed=0 uav.count=1: step {res['step']} of 600" in text


DEFAULT_SIGNALS = [sys.executable, "-c",
                   "import os, signal, sys\n"
                   "signal.signal(signal.SIGINT, signal.SIG_DFL)\n"
                   "os.execv(sys.executable, [sys.executable, *sys.argv[1:]])"]


@pytest.mark.xdist_group("learned-reference")
@pytest.mark.slow
@pytest.mark.parametrize("jobs", [1, 2])
def test_killed_during_a_training_the_rerun_goes_on_from_its_checkpoint(reference, tmp_path, jobs):
    """kill -9 while an agent trains; the rerun trains only what was left of the agents (each from its
    last checkpoint) and ends with the uninterrupted study's bytes."""
    spec, ref, _, _ = reference
    out = tmp_path / "killed"
    env = {**os.environ, PAUSE_ENV: "2", SEGMENT_ENV: "0"}  # held after two stretches (one checkpoint each)
    proc = subprocess.Popen(DEFAULT_SIGNALS + ["-m", "desim_cli.main", "sweep", spec, "--out", str(out), "--jobs",
                                               str(jobs), "--no-progress"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env,
                            start_new_session=True)
    lines = []
    try:
        for line in proc.stderr:
            lines.append(line)
            if line.startswith(PAUSE_ENV):
                break
        assert proc.poll() is None, "".join(lines)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stderr.close()
    store = SweepStore(out)
    st = store.status()
    assert st.agents["training"], "no training was in flight"
    before = sum(store.agents.progress(e["agent_id"])["step"] for e in st.agents["training"]) \
        + 600 * len(st.agents["trained"])  # a training's checkpoint is at its log's last row
    assert before > 0
    res, sw = sweep(spec, out)
    assert res.train_steps == 4 * 600 - before  # nothing trained twice
    assert res.trained == 4 - len(st.agents["trained"])
    assert (out / "results.csv").read_bytes() == (ref / "results.csv").read_bytes()
    for aid in sw.agents:  # and the agents themselves are the uninterrupted ones
        for name in ("policy.pt", "best.pt", "log.csv", "eval.csv"):
            a = (store.agents.dir(aid) / name).read_bytes()
            b = (SweepStore(ref).agents.dir(aid) / name).read_bytes()
            assert a == b or name == "log.csv" and _without_rate(a) == _without_rate(b), (aid, name)
    assert not [f for f in out.rglob("*") if is_temporary(f.name)]


def _without_rate(log: bytes) -> list[list[str]]:
    """log.csv without its steps_per_s column (a wall-clock rate)."""
    rows = list(csv.reader(log.decode().splitlines()))
    return [r[:-1] for r in rows]


@pytest.mark.xdist_group("learned-reference")
@pytest.mark.slow
def test_the_learned_study_is_the_same_bytes_on_every_backend(reference, tmp_path):
    """The small learned study (4 agents) on the pool and on a local Ray instance: the in-process bytes."""
    os.environ.setdefault("RAY_DISABLE_USAGE_STATS", "1")
    spec, ref_out, _, _ = reference
    ref = (ref_out / "results.csv").read_bytes()
    pool, _ = sweep(spec, tmp_path / "pool", jobs=2)
    assert pool.failed == 0 and pool.agents == 4 and (tmp_path / "pool" / "results.csv").read_bytes() == ref
    ray, rsw = sweep(spec, tmp_path / "ray", backend="ray", jobs=2)
    assert ray.failed == 0 and (tmp_path / "ray" / "results.csv").read_bytes() == ref
    assert json.loads((rsw.store.agents.dir(next(iter(rsw.agents))) / "agent.json").read_text())["backend"] == "ray"


def test_the_shipped_learned_study_plans_what_its_comment_says():
    """scenarios/sweep_learned.toml: 3 UAV counts x 2 training seeds = 6 agents, 36 runs (its header)."""
    plan = expand(load_spec(STUDY))
    assert len(agents_of(plan)) == 6 and len(plan) == 36
    assert "6 agents" in STUDY.read_text() and "36 runs" in STUDY.read_text()


def test_a_learned_policy_is_summarised_over_its_training_seeds():
    """The unit of a learned policy's interval is the training seed (its evaluation seeds nested in it);
    a baseline's stays the evaluation seed."""
    from analysis.confidence import t_interval
    from analysis.sweep.plot import unit_interval

    def rec(policy, seed, train_seed, age):
        return {"policy": policy, "seed": seed, "train_seed": train_seed, "vary": {"uav.count": 2},
                "summary": {"ergodic_age": age}}

    ages = {0: (10.0, 11.0, 12.0), 1: (14.0, 15.0, 16.0)}  # training seed -> ages over evaluation seeds 0, 1, 2
    records = [rec("drl@fa", s, t, a) for t, row in ages.items() for s, a in enumerate(row)]
    records += [rec("greedy", s, None, a) for s, a in enumerate((9.0, 9.5, 10.0))]
    iv = unit_interval(records, "ergodic_age", "drl@fa", "uav.count", 2)
    assert (iv.n, iv.mean) == (2, 13.0)
    assert iv.half_width == pytest.approx(t_interval([11.0, 15.0]).half_width)  # 12.71 x 2: two units
    base = unit_interval(records, "ergodic_age", "greedy")
    assert (base.n, base.mean) == (3, 9.5)


@pytest.mark.xdist_group("learned-reference")
def test_compare_summarises_a_family_of_run_folders_over_its_training_seeds(reference, tmp_path, capsys):
    """`compare --policies random,A+B`: the agents of one point and two training seeds as one policy; its
    interval is over the two seeds' means, and each is what `compare` gives for that folder alone."""
    from analysis.confidence import t_interval

    _, out, _, sw = reference
    run = next(r for r in sw.plan if r.agent is not None)
    folders = sorted({str(SweepStore(out).agents.dir(r.agent_id)) for r in sw.plan
                      if r.agent is not None and r.vary == run.vary}, key=lambda f: f)
    assert len(folders) == 2
    sc = tmp_path / "point.toml"
    sc.write_text(run.scenario_toml)
    args = ["compare", "-s", str(sc), "--slots", "200", "--replications", "2", "--seed", "3", "--json", "--no-progress"]
    assert main([*args, "--policies", "random," + "+".join(folders), "--out", str(tmp_path / "c")]) == 0
    random, fam = json.loads(capsys.readouterr().out)
    alone = []
    for f in folders:
        assert main([*args, "--policies", f, "--out", str(tmp_path / "one")]) == 0
        alone.append(json.loads(capsys.readouterr().out)[0]["ergodic_age"])
    seeds = [json.loads((Path(f) / "config.json").read_text())["seed"] for f in folders]
    assert fam["training_seeds"] == seeds and fam["per_training_seed"]["ergodic_age"] == pytest.approx(alone)
    assert fam["ergodic_age"] == pytest.approx(sum(alone) / 2)
    assert fam["ci95"]["ergodic_age"]["half_width"] == pytest.approx(t_interval(alone).half_width)
    assert [r["seed"] for r in fam["replications"]] == [r["seed"] for r in random["replications"]] == [3, 4]
    assert main([*args, "--policies", f"{folders[0]}+{tmp_path}", "--out", str(tmp_path / "bad")]) == 2
    assert "is not a trained run folder" in capsys.readouterr().err


def test_an_lstm_drl_agent_does_not_depend_on_what_its_process_trained_before(tmp_path):
    """The online LSTM is trained once per traffic model and process; training it must not move torch's
    global generator, or an LSTM-DRL agent would differ between a fresh worker and one that had the LSTM
    cached (so between --jobs 1 and --jobs 2)."""
    import desim_uav.prediction.lstm as lstm
    from analysis.sweep.worker import execute
    from desim_uav.scenario import dump_toml, load_scenario

    sc = load_scenario("paper").override({"observation.lstm_train_slots": 1024})
    from analysis.sweep.training import TrainSettings, make_agent

    train = TrainSettings("tuned", 400, (0, 1), {"update.learning_starts": 100, "horizon": 100})
    first, second = (make_agent("drl@lstm", dump_toml(sc, with_docs=False), (), train, s) for s in (0, 1))
    lstm._CACHE.clear()
    alone = execute(second.task({}))  # a fresh process: the LSTM is trained for this agent
    lstm._CACHE.clear()
    execute(first.task({}))
    after = execute(second.task({}))  # the LSTM cached by another agent's training
    assert alone["finished"] and after["finished"]
    assert alone["files"]["policy.pt"] == after["files"]["policy.pt"]
