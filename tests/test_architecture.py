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
