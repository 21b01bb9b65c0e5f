"""Checkpoints you can trust: atomic writes, and loading that never runs code.

A checkpoint is one ``torch.save`` file of plain containers and tensors, read
back with ``torch.load(weights_only=True)``. It is written to a temporary file
in the run folder and renamed over the old one, so a kill at any moment leaves
either the previous checkpoint or the new one, never a truncated file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from desim_uav.atomic import atomic_path
from desim_uav.errors import DesimError

FORMAT = "desim-uav-dqn"
VERSION = 2
FILENAME = "checkpoint.pt"
#: the trained weights alone (no replay memory, no optimiser): what a policy loads
POLICY_FILENAME = "policy.pt"
#: the held-out best weights of a run trained with held-out selection (``eval``, policies/dqn/selection.py)
BEST_FILENAME = "best.pt"
#: the held-out evaluations' log beside them
EVAL_LOG = "eval.csv"


def network_spec(ck: dict[str, Any]) -> dict[str, Any]:
    """The network spec of a checkpoint (:func:`policies.dqn.network.network_from_spec`). Files written
    before checkpoints carried it (same version, no ``network`` entry) get it from their settings."""
    if "network" in ck:
        return ck["network"]
    cfg, n_in, n_act = ck["config"], ck["n_inputs"], ck["n_actions"]
    if cfg.get("network", "mlp") == "mlp":
        return {"kind": "mlp", "n_inputs": n_in, "n_actions": n_act, "hidden": list(cfg.get("hidden", (64, 128, 128, 64)))}
    n_devices = n_act // 5 - 1
    return {"kind": "device", "n_devices": n_devices, "n_uavs": (n_in - 3 * n_devices) // 5,
            "width": cfg.get("device_width", 64), "move_features": bool(cfg.get("move_features", False)),
            "grid_cells": 11, "decomposed": bool(cfg.get("decompose", False))}


def save(run_dir: Path, payload: dict[str, Any], filename: str = FILENAME) -> Path:
    run_dir.mkdir(parents=True, exist_ok=True)
    target = run_dir / filename
    with atomic_path(target, fsync=True) as tmp, open(tmp, "wb") as fh:
        torch.save({"format": FORMAT, "version": VERSION, **payload}, fh)
    return target


def load(run_dir: Path, filename: str = FILENAME) -> dict[str, Any]:
    """The checkpoint of ``run_dir``; a clear :class:`DesimError` for a damaged or foreign file."""
    path = Path(run_dir) / filename
    if not path.exists():
        raise DesimError(f"{run_dir}: no {filename}; train one with `desim-uav train --out {run_dir}`")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated zip, pickle with code, wrong file...
        raise DesimError(
            f"{path}: not a readable desim-uav checkpoint ({exc.__class__.__name__}); it may be truncated or "
            "foreign — delete it or train into a new --out folder"
        ) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise DesimError(f"{path}: not a desim-uav DQN checkpoint (format {data.get('format') if isinstance(data, dict) else type(data).__name__!r})")
    if data.get("version") != VERSION:
        raise DesimError(f"{path}: checkpoint version {data.get('version')}, but this desim-uav reads version {VERSION} "
                         f"only; retrain it with `desim-uav train --out NEW_FOLDER`")
    return data
