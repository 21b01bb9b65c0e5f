"""A Stable-Baselines3 model trained on ``desim_uav/UavAoI-v0`` as a policy: ``--policy sb3:MODEL.zip``.

The model acts greedily (``predict(deterministic=True)``) on the state the
environment would show each UAV (:class:`policies.state_policy.StatePolicy`),
so ``simulate``, ``compare`` and ``sweep`` run it on the same slots as every
other policy. SB3 does not store which traffic predictor filled the state's
activity block during training: give the one it was trained with
(``--predictor fa`` or ``sb3:MODEL.zip@fa``); without one the scenario's is used.
Like the environment, it passes the model's action on unmasked (a device taken
by an earlier UAV or a move off the grid falls under the scenario's conflict rules).

Stable-Baselines3 is an optional extra (``pip install -e .[sb3]``).
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from desim_uav.errors import DesimError
from policies.state_policy import StatePolicy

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

    def choose(self, x: np.ndarray, invalid: np.ndarray) -> int:
        action, _ = self.model.predict(x, deterministic=True)
        return int(action)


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
