"""A Stable-Baselines3 model trained on ``desim_uav/UavAoI-v0`` as a policy: ``--policy sb3:MODEL.zip``.

The model acts greedily (``predict(deterministic=True)``) on the state the
environment would show each UAV (:class:`policies.state_policy.StatePolicy`),
so ``simulate``, ``compare`` and ``sweep`` run it on the same slots as every
other policy. SB3 does not store which scenario and traffic predictor the model
was trained on: :func:`save` writes them beside the zip (``MODEL.zip.desim.json``,
docs/FORMATS.md). With that sidecar the model is fed its training predictor
(unless ``--predictor`` or ``sb3:MODEL.zip@P`` says otherwise, as for a run
folder), and a run on another scenario is refused; without it a warning says
that neither is known. Like the environment, it passes the model's action on unmasked (a device taken
by an earlier UAV or a move off the grid falls under the scenario's conflict rules).

Stable-Baselines3 is an optional extra (``pip install -e .[sb3]``).
"""

from __future__ import annotations

import json
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from desim_uav.atomic import atomic_write_text
from desim_uav.errors import DesimError
from desim_uav.scenario import scenario_digest
from policies.state_policy import StatePolicy

#: the sidecar of MODEL.zip is MODEL.zip + SIDECAR
SIDECAR = ".desim.json"

#: the SB3 algorithms whose saved models act on a Discrete action space, tried in this order
ALGORITHMS = ("DQN", "PPO", "A2C", "QRDQN", "MaskablePPO")


class Sb3Policy(StatePolicy):
    def __init__(self, path: str | Path, algorithm: str | None = None):
        super().__init__()
        self.path = Path(path)
        self.name = f"sb3:{self.path}"
        if not self.path.is_file() or not zipfile.is_zipfile(self.path):
            raise DesimError(f"sb3:{path}: not a saved Stable-Baselines3 model (.zip); give the file model.save() wrote")
        self.model = _load(self.path, algorithm)
        shape = getattr(self.model.observation_space, "shape", None)
        self.n_inputs = int(shape[0]) if shape else None
        self.trained_on = _read_sidecar(self.path)
        if self.trained_on is None:
            warnings.warn(f"sb3:{path} has no {self.path.name}{SIDECAR}: the scenario and predictor it was trained "
                          "on are unknown, so it is fed --predictor or the scenario's; save models with "
                          "policies.sb3.save(model, path, env)", stacklevel=2)
        else:
            self.predictor = self.trained_on["predictor"]

    def _reset(self, context) -> None:
        super()._reset(context)
        if self.trained_on is not None and scenario_digest(context.scenario) != self.trained_on["scenario_digest"]:
            raise DesimError(
                f"{self.name} was trained on scenario {self.trained_on['scenario']!r} (digest "
                f"{self.trained_on['scenario_digest']}), and this run's {context.scenario.name!r} differs (digest "
                f"{scenario_digest(context.scenario)}); run it on its own scenario, or delete {self.path}{SIDECAR} "
                "to run it anyway")

    def choose(self, x: np.ndarray, invalid: np.ndarray) -> int:
        action, _ = self.model.predict(x, deterministic=True)
        return int(action)


def save(model: Any, path: str | Path, env: Any) -> Path:
    """``model.save(path)`` and, beside the zip, the scenario digest and predictor of ``env`` (the
    ``desim_uav/UavAoI-v0`` env it was trained on, wrappers allowed). Returns the zip's path."""
    view = env.unwrapped.view
    zip_path = Path(path) if str(path).endswith(".zip") else Path(f"{path}.zip")  # SB3 adds .zip the same way
    zip_path.parent.mkdir(parents=True, exist_ok=True)
    model.save(str(zip_path))
    doc = {"scenario": view.scenario.name, "scenario_digest": scenario_digest(view.scenario),
           "predictor": view.predictor, "n_devices": view.n_devices}
    atomic_write_text(Path(f"{zip_path}{SIDECAR}"), json.dumps(doc, indent=2, sort_keys=True) + "\n")
    return zip_path


def _read_sidecar(path: Path) -> dict[str, Any] | None:
    side = Path(f"{path}{SIDECAR}")
    if not side.is_file():
        return None
    try:
        doc = json.loads(side.read_text(encoding="utf-8"))
        if not all(isinstance(doc.get(k), str) for k in ("scenario", "scenario_digest", "predictor")):
            raise ValueError
    except (ValueError, UnicodeDecodeError):
        raise DesimError(f"{side}: not a sidecar that policies.sb3.save wrote; delete it or save the model again") from None
    return doc


def _load(path: Path, algorithm: str | None):
    try:
        import stable_baselines3 as sb3
    except ImportError:
        raise DesimError("sb3: policies need Stable-Baselines3; install it with `pip install -e .[sb3]` "
                         "(or `pip install stable-baselines3`)") from None
    classes = {name: getattr(sb3, name) for name in ALGORITHMS if hasattr(sb3, name)}
    try:
        import sb3_contrib
    except ImportError:
        sb3_contrib = None
    if sb3_contrib is not None:
        classes.update({name: getattr(sb3_contrib, name) for name in ALGORITHMS if hasattr(sb3_contrib, name)})
    if algorithm is not None:
        if algorithm not in classes:
            raise DesimError(f"sb3: unknown algorithm {algorithm!r}; choose one of {', '.join(classes)}")
        return classes[algorithm].load(str(path), device="cpu")
    for cls in classes.values():
        try:
            return cls.load(str(path), device="cpu")
        except Exception:  # a model saved by another algorithm: try the next
            continue
    raise DesimError(f"sb3:{path}: none of {', '.join(classes)} could load it; is it a model of this environment?")
