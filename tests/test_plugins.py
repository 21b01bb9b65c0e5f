"""A user's policy from the command line and in sweeps: by its import path (module:Class) and through the
entry point group desim_uav.policies of an installed package; the README's example as written."""

from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from analysis import simulate

ROOT = Path(__file__).resolve().parents[1]
EXE = [sys.executable, "-m", "desim_cli.main"]


def readme_policy() -> str:
    """The README's "Writing a policy" example, as written."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("### Writing a policy"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_python_example_runs_as_written(capsys):
    """The README's "From Python" block: a spec through analysis.simulate, the record summarised."""
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```python\n(.*?)```", text[text.index("From Python:"):], re.S).group(1)
    scope: dict = {}
    exec(compile(block, "README.md", "exec"), scope)
    assert scope["rec"].meta["predictor"] == "bayes" and scope["rec"].meta["policy"] == "greedy"
    assert "ergodic_age" in capsys.readouterr().out


def test_the_readme_policy_runs_as_written():
    from policies import registry

    scope: dict = {}
    exec(compile(readme_policy(), "README.md", "exec"), scope)  # registers "nearest"
    try:
        rec = simulate("paper", "nearest", slots=200, seed=1)
    finally:
        registry._USER.pop("nearest")
    assert rec.meta["policy"] == "nearest"
    served = rec.arrays["served"]
    assert (served >= 0).any()  # it schedules devices


def _cli(tmp_path, *argv, env=None):
    return subprocess.run(EXE + list(argv), capture_output=True, text=True, cwd=tmp_path, timeout=300,
                          env={**os.environ, **(env or {})})


def test_module_class_on_the_command_line_and_in_a_sweep(tmp_path):
    (tmp_path / "mypolicies.py").write_text(readme_policy())
    r = _cli(tmp_path, "simulate", "-s", "paper", "-p", "mypolicies:Nearest", "-n", "150", "--json", "--no-progress")
    assert r.returncode == 0, r.stderr
    direct = simulate("paper", _load(tmp_path)(), slots=150, seed=0)
    assert json.loads(r.stdout)["deliveries"] == int(direct.arrays["deliveries"].sum())
    spec = tmp_path / "s.toml"
    spec.write_text('scenario = "paper"\npolicies = ["random", "mypolicies:Nearest"]\nseeds = [0, 1]\nslots = 80\n')
    r = _cli(tmp_path, "sweep", "run", str(spec), "--out", "out", "--no-progress")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((tmp_path / "out" / "results.csv").open()))
    assert sorted({row["policy"] for row in rows}) == ["mypolicies:Nearest", "random"] and len(rows) == 4
    for bad, words in (("mypolicies:Nope", "module mypolicies has no 'Nope'"),
                       ("nomodule:X", "no module named 'nomodule'"), ("os:path", "not a policy class")):
        r = _cli(tmp_path, "simulate", "-s", "paper", "-p", bad, "-n", "10")
        assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr, r.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text('scenario = "paper"\npolicies = ["mypolicies:Nope"]\nseeds = [0]\nslots = 80\n')
    r = _cli(tmp_path, "sweep", "run", str(bad), "--out", "out2")
    assert r.returncode == 2 and "policies[0]: policy 'mypolicies:Nope'" in r.stderr, r.stderr


def _load(folder: Path):
    sys.path.insert(0, str(folder))
    try:
        import mypolicies
    finally:
        sys.path.remove(str(folder))
    return mypolicies.Nearest


def test_an_installed_package_offers_policies_by_entry_point(tmp_path):
    """A distribution on the path whose entry_points.txt names a policy in group desim_uav.policies."""
    site = tmp_path / "site"
    (site / "nearest_pkg-1.0.dist-info").mkdir(parents=True)
    (site / "nearest_pkg-1.0.dist-info" / "METADATA").write_text("Metadata-Version: 2.1\nName: nearest-pkg\nVersion: 1.0\n")
    (site / "nearest_pkg-1.0.dist-info" / "entry_points.txt").write_text(
        "[desim_uav.policies]\nstalest = nearest_policies:Nearest\n")
    (site / "nearest_policies.py").write_text(readme_policy().replace('@register("nearest")\n', ""))
    env = {"PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")])}
    r = _cli(tmp_path, "policies", env=env)
    assert r.returncode == 0 and re.search(r"^stalest\s", r.stdout, re.M), r.stdout + r.stderr
    r = _cli(tmp_path, "compare", "-s", "paper", "--policies", "random,stalest", "-n", "100", "-r", "2", "--json",
             "--no-progress", "--out", "c", env=env)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert [x["policy"] for x in res] == ["random", "stalest"]
    assert not np.isclose(res[0]["ergodic_age"], res[1]["ergodic_age"])


def test_the_readme_sb3_example_runs_as_written(tmp_path, monkeypatch):
    """The README's Stable-Baselines3 block, run in a fresh folder: the model and its sidecar, then compare."""
    import pytest

    pytest.importorskip("stable_baselines3")
    text = (ROOT / "README.md").read_text()
    block = next(b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "policies.sb3 import save" in b)
    monkeypatch.chdir(tmp_path)
    import torch

    threads = torch.get_num_threads()
    try:
        exec(compile(block, "README.md", "exec"), {})
    finally:
        torch.set_num_threads(threads)
    assert (tmp_path / "out" / "model.zip").is_file() and (tmp_path / "out" / "model.zip.desim.json").is_file()
    r = _cli(tmp_path, "compare", "-s", "paper", "--policies", "random,greedy,sb3:out/model.zip", "-n", "100",
             "-r", "2", "--json", "--no-progress", "--out", "cmp")
    assert r.returncode == 0 and "warning" not in r.stderr, r.stderr
    assert [x["predictor"] for x in json.loads(r.stdout)] == ["stationary", "fa", "fa"]
