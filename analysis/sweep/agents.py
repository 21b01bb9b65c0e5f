"""The agents of learned policies, one folder each: ``ROOT/<id>/`` (a ``desim-uav train`` run folder).

::

    ROOT/<id>/             checkpoint.pt, policy.pt, best.pt, log.csv, eval.csv, config.json, scenario.toml
    ROOT/<id>/agent.json   written once the agent is trained (its entry, host, backend, attempts)
    ROOT/<id>.error.json   a training that raised

A sweep keeps its agents in ``DIR/agents``, the figures in ``OUT/agents``.
Every file is written atomically by the driver alone, the checkpoint last, so
a folder holds at any moment a state a training can go on from.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from analysis.sweep.training import AgentSpec
from desim_uav.atomic import atomic_write_bytes, atomic_write_text, is_temporary

#: an agent's files a run needs to act (the rest, checkpoint.pt above all, only a training does)
POLICY_FILES = ("best.pt", "policy.pt", "config.json", "scenario.toml")
#: written last, so a checkpoint on disk never runs ahead of the log it truncates on resume
CHECKPOINT = "checkpoint.pt"
AGENT_DONE = "agent.json"
TRAINED, TRAINING, TO_DO = "trained", "training", "to do"


def _json(obj: Any) -> str:
    return json.dumps(obj, indent=1, sort_keys=True, allow_nan=False,
                      default=lambda o: o.item() if hasattr(o, "item") else str(o))


class AgentStore:
    """The agents under ``root``; see the module docstring."""

    def __init__(self, root: str | Path):
        self.root = Path(root)

    def folders(self) -> list[Path]:
        return sorted(p for p in self.root.iterdir() if p.is_dir()) if self.root.is_dir() else []

    def dir(self, aid: str) -> Path:
        return self.root / aid

    def error_path(self, aid: str) -> Path:
        return self.root / f"{aid}.error.json"

    def is_trained(self, aid: str) -> bool:
        return (self.dir(aid) / AGENT_DONE).exists()

    def state(self, aid: str) -> str:
        """:data:`TRAINED`, :data:`TRAINING` (a checkpoint to go on from) or :data:`TO_DO`."""
        if self.is_trained(aid):
            return TRAINED
        return TRAINING if (self.dir(aid) / CHECKPOINT).exists() else TO_DO

    def files(self, aid: str, names: tuple[str, ...] | None = None) -> dict[str, bytes]:
        """The agent folder's files (``names`` only, where given), name -> bytes; none before its first stretch."""
        folder = self.dir(aid)
        if not folder.is_dir():
            return {}
        return {p.name: p.read_bytes() for p in sorted(folder.iterdir())
                if p.is_file() and p.name != AGENT_DONE and not is_temporary(p.name)
                and (names is None or p.name in names)}

    def policy_files(self, aid: str) -> dict[str, bytes]:
        """What a run of the agent needs to act: its weights (``best.pt`` or ``policy.pt``), settings, scenario."""
        return self.files(aid, POLICY_FILES)

    def write(self, agent: AgentSpec, result: dict[str, Any], attempts: int, backend: str) -> bool:
        """Write what a training stretch returned; returns whether the agent is trained."""
        folder = self.dir(agent.agent_id)
        folder.mkdir(parents=True, exist_ok=True)
        files = result["files"]
        for name in sorted(files, key=lambda n: n == CHECKPOINT):  # the checkpoint last
            atomic_write_bytes(folder / name, files[name])
        self.error_path(agent.agent_id).unlink(missing_ok=True)
        if result["finished"]:
            record = {**agent_entry(agent), "host": result["host"], "attempts": attempts, "backend": backend}
            atomic_write_text(folder / AGENT_DONE, _json(record) + "\n")
        return bool(result["finished"])

    def write_error(self, agent: AgentSpec, result: dict[str, Any], attempts: int, backend: str) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        record = {**agent_entry(agent), "message": result.get("message") or "unknown error",
                  "error": result["error"], "attempts": attempts, "host": result.get("host"), "backend": backend}
        atomic_write_text(self.error_path(agent.agent_id), _json(record) + "\n")

    def error(self, aid: str) -> dict[str, Any] | None:
        return read_json(self.error_path(aid))

    def progress(self, aid: str) -> dict[str, Any]:
        """What the agent folder says so far: the steps of its log and its latest held-out score."""
        out: dict[str, Any] = {"step": 0, "held_out": None}
        folder = self.dir(aid)
        for name, key in (("log.csv", "step"), ("eval.csv", "held_out")):
            rows = _csv_rows(folder / name)
            if rows:
                last = rows[-1]
                out[key] = int(float(last["step"])) if key == "step" else {k: _number(v) for k, v in last.items()}
        return out


def agent_entry(agent: AgentSpec) -> dict[str, Any]:
    return {"agent_id": agent.agent_id, "policy": agent.policy, "predictor": agent.predictor,
            "train_seed": agent.train_seed, "steps": agent.steps, "vary": dict(agent.vary)}


def read_json(p: Path) -> dict[str, Any] | None:
    if not p.exists():
        return None
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError):
        return {"error": "unreadable error record", "attempts": 0}


def _csv_rows(p: Path) -> list[dict[str, str]]:
    try:
        with p.open(newline="") as fh:
            return list(csv.DictReader(fh))
    except OSError:
        return []


def _number(v: str) -> Any:
    try:
        return float(v)
    except ValueError:
        return v
