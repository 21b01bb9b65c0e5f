"""The layers of setup.cfg's import-linter contracts hold, and the check can fail."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = shutil.which("lint-imports", path=str(Path(sys.executable).parent)) or shutil.which("lint-imports")
pytestmark = pytest.mark.skipif(LINT is None, reason="import-linter is a dev extra (pip install -e .[dev])")

CONTRACTS = (
    "One-way layers",
    "No import cycles",
    "The paper's equations (desim_uav.model) are pure",
    "The simulator and the baselines run without torch",
)


def _lint(cwd: Path, config: Path, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([LINT, "--config", str(config), "--no-cache"], cwd=cwd, capture_output=True, text=True,
                          env=env, timeout=120)


def test_the_repository_keeps_every_contract():
    res = _lint(ROOT, ROOT / "setup.cfg")
    out = " ".join(res.stdout.split())  # the report wraps long names
    assert res.returncode == 0, res.stdout + res.stderr
    assert "4 kept, 0 broken" in out
    for name in CONTRACTS:
        assert name in out, f"contract {name!r} is gone from setup.cfg"


def test_an_upward_import_breaks_the_layers(tmp_path):
    """The same kind of contract on a two-package toy whose lower layer imports the upper one."""
    for pkg, body in (("low", "import high.top\n"), ("high", "")):
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
        (tmp_path / pkg / ("core.py" if pkg == "low" else "top.py")).write_text(body)
    cfg = tmp_path / "setup.cfg"
    cfg.write_text("[importlinter]\nroot_packages =\n    low\n    high\n\n"
                   "[importlinter:contract:layers]\nname = toy layers\ntype = layers\nlayers =\n    high\n    low\n")
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    res = _lint(tmp_path, cfg, env)
    assert res.returncode != 0
    assert "low.core -> high.top" in res.stdout


def test_the_core_resolves_no_name_through_the_upper_packages():
    """desim_uav reaches the upper packages neither by import (import-linter, above) nor at run time: no entry
    point lookup, no import_module or __import__ at all."""
    hits = []
    for path in (ROOT / "desim_uav").rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        for word in ("entry_points", "import_module", "__import__", "importlib"):
            if word in text:
                hits.append(f"{path.relative_to(ROOT)}: {word}")
    assert not hits, hits
    cfg = (ROOT / "setup.cfg").read_text(encoding="utf-8")
    assert "desim_uav.policy_specs" not in cfg
    layers = cfg.split("[importlinter:contract:layers]")[1].split("[")[0]
    assert "desim_cli | benchmarks" in layers, "benchmarks left the top layer"


def test_the_core_refuses_names_and_points_at_the_resolver():
    from desim_uav.errors import DesimError
    from desim_uav.scenario import preset
    from desim_uav.simulation import simulate
    from desim_uav.world import build_world
    from policies import make_policy

    with pytest.raises(DesimError, match="built World.*analysis.simulate"):
        simulate(preset("paper"), make_policy("random"), 5)
    with pytest.raises(DesimError, match="policy object.*analysis.simulate"):
        simulate(build_world(preset("paper")), "greedy@fa", 5)
    with pytest.raises(DesimError, match="takes a Scenario.*load_scenario"):
        build_world("paper")


def test_one_simulate_command_converts_its_scenario_once_and_builds_one_world(monkeypatch, tmp_path):
    """From the command line to the recorder: one preset lookup or file read, one world."""
    from desim_cli.main import main
    from desim_uav import world as world_mod
    from desim_uav.scenario import toml_io

    counts = {"preset": 0, "file": 0, "world": 0}

    def counted(key, fn):
        def wrapper(*a, **k):
            counts[key] += 1
            return fn(*a, **k)
        return wrapper

    monkeypatch.setattr(toml_io, "preset", counted("preset", toml_io.preset))
    monkeypatch.setattr(toml_io, "load_toml", counted("file", toml_io.load_toml))
    init = world_mod.World.__init__
    monkeypatch.setattr(world_mod.World, "__init__", counted("world", init))
    assert main(["simulate", "-s", "paper", "-p", "greedy@fa", "-n", "50", "--no-progress"]) == 0
    assert counts == {"preset": 1, "file": 0, "world": 1}
    path = tmp_path / "case.toml"
    path.write_text('base = "paper"\n[uav]\ncount = 3\n')
    counts.update(preset=0, world=0)
    assert main(["simulate", "-s", str(path), "-p", "random", "-n", "50", "--no-progress"]) == 0
    assert counts["file"] == 1 and counts["world"] == 1
