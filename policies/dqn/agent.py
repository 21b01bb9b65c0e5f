"""A trained run folder as a policy: ``desim-uav simulate --policy RUN_DIR``."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import torch

from desim_uav.envs.features import cell_fraction
from desim_uav.errors import DesimError
from desim_uav.observation import PolicyContext
from policies.dqn import checkpoint
from policies.dqn.layers import masked_argmax
from policies.dqn.network import network_from_spec
from policies.state_policy import StatePolicy


class DqnPolicy(StatePolicy):
    """Greedy actions of a trained Q-network, one UAV after another as in training.

    ``predictor`` is the traffic predictor the network was trained with; the
    experiment runner feeds the simulation that predictor unless told otherwise.
    It is written by training (:func:`policies.dqn.train.train`) and read with
    :meth:`load`. Inference runs the same weights as plain numpy matrix products (in float64, so a
    state's decision does not depend on the batch it is scored in: :mod:`desim_uav.lockstep`), which is
    several times faster than torch's module dispatch for one state;
    ``use_torch=True`` runs the torch network instead (they agree, tested). A decentralised learner's
    network (``learner = "independent" | "vdn"``) acts with ``simultaneous``: every UAV from the slot's
    start, as it was trained (:class:`~policies.state_policy.StatePolicy`).
    """

    def __init__(self, q: torch.nn.Module, n_inputs: int, predictor: str, run_dir: str, use_torch: bool = False,
                 simultaneous: bool = False):
        super().__init__()
        self.simultaneous = bool(simultaneous)
        self.q = q.eval()
        self.n_inputs = n_inputs
        self.predictor = predictor
        self.name = str(run_dir)
        self.use_torch = use_torch
        self._forward = self.q.numpy_forward(fixed=True)  # float64: the same decisions in any batch

    def q_values(self, x: np.ndarray) -> np.ndarray:
        """Q(s, .) for one float32 state (or a batch of them), in numpy."""
        return self._forward(x)

    @classmethod
    def load(cls, run_dir: str | Path, weights: str = "auto") -> DqnPolicy:
        """The network of ``run_dir``: its ``policy.pt`` (weights only), else the full checkpoint.

        A run trained with held-out evaluations (the ``eval`` group, policies/dqn/selection.py)
        acts with its best-scoring weights, ``best.pt``; ``weights="last"`` takes the last
        weights of any run, ``weights="best"`` insists on ``best.pt``.
        """
        run_dir = Path(run_dir)
        if weights not in ("auto", "best", "last"):
            raise DesimError(f"weights: expected 'auto', 'best' or 'last', got {weights!r}")
        best = run_dir / checkpoint.BEST_FILENAME
        if weights == "best" and not best.exists():
            raise DesimError(f"{run_dir}: no {checkpoint.BEST_FILENAME}; train with held-out selection (--set eval.every=N) to keep the best weights")
        if weights == "best" or (weights == "auto" and best.exists()):  # best.pt: only held-out selection writes it
            name = checkpoint.BEST_FILENAME
        elif (run_dir / checkpoint.POLICY_FILENAME).exists():
            name = checkpoint.POLICY_FILENAME
        else:
            name = checkpoint.FILENAME
        ck = checkpoint.load(run_dir, name)
        q = network_from_spec(checkpoint.network_spec(ck))  # its buffers (device cells, move steps) load below
        q.load_state_dict(ck["q"])
        learner = ck.get("config", {}).get("learner", "central")
        policy = cls(q, ck["n_inputs"], ck["predictor"], str(run_dir), simultaneous=learner != "central")
        if policy.simultaneous:  # its agents' view is the one it was trained with, whatever it runs on
            policy.view = tomllib.loads(ck["scenario_toml"])["observation"]["view"]
        return policy

    def _reset(self, context: PolicyContext) -> None:
        super()._reset(context)
        cells = getattr(self.q, "device_cells", None)  # the per-device network holds the layout it was trained on
        if cells is not None:
            here = cell_fraction(context.device_cell, context.cells).astype(np.float32)
            if cells.shape != here.shape or not np.allclose(cells.numpy(), here, atol=1e-6):
                raise DesimError(
                    f"{self.name} is a per-device network trained for other device positions than this "
                    "scenario's; evaluate it on the layout it was trained on, or train one for this scenario"
                )
        torch.set_num_threads(1)

    def choose(self, x: np.ndarray, invalid: np.ndarray) -> int:
        """argmax of Q(x, .) over the valid actions."""
        return int(self.choose_batch(x[None], invalid[None])[0])

    def choose_batch(self, xs: np.ndarray, invalid: np.ndarray) -> np.ndarray:
        """argmax of Q(x, .) over the valid actions of each state, one forward pass for the batch."""
        if self.use_torch:
            with torch.inference_mode():
                return masked_argmax(self.q(torch.from_numpy(xs)), torch.from_numpy(~invalid)).numpy()
        q = self._forward(xs)
        q[invalid] = -np.inf
        return q.argmax(1)


def is_run_dir(path: str) -> bool:
    p = Path(path)
    return p.is_dir() and ((p / checkpoint.POLICY_FILENAME).exists() or (p / checkpoint.FILENAME).exists())


def run_config(path: str) -> dict:
    return json.loads((Path(path) / "config.json").read_text())
