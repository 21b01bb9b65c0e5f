"""Held-out evaluation during training, and the run's best weights (``DqnConfig.eval``; not in the paper).

As Stable-Baselines3's ``EvalCallback`` does: at the first episode end after
every ``eval.every`` steps, and once more at the end of the run, the greedy
policy of the current weights is simulated for ``eval.episodes`` runs of
``eval.slots`` slots on held-out seeds ``EVAL_SEED + i``, side by side
(:func:`desim_uav.lockstep.simulate_many`: the runs' records are those of one run at a time). Its mean reward r(t)
of eq. (reward_function), the quantity the DQN maximises, is the score.

* ``eval.csv`` in the run folder lists every evaluation (step, score, ergodic AoI, regret).
* ``best.pt`` holds the weights with the best score so far (written atomically).
* A run trained this way acts with its best weights: :meth:`policies.dqn.agent.DqnPolicy.load`
  picks ``best.pt`` where the run folder has one (only held-out selection writes it), ``policy.pt``
  otherwise (``weights="last"`` asks for the last weights explicitly).

The held-out seeds are fixed, so the selection is reproducible; they are not the
seeds the documentation evaluates on (100-109, 1000-1009), so selecting on them
does not look at the test data. Training episodes draw their seeds from the
trainer's own generator and do not meet them except by a 1-in-10^8 chance.
The evaluations use their own random streams: the training run's generators,
and so its weights, are the same with and without evaluations (tested). The
checkpoint also holds the best weights, so a resumed run puts ``best.pt`` and
``eval.csv`` back to what its checkpoint knew.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from desim_uav.atomic import atomic_write_text
from desim_uav.lockstep import simulate_many
from desim_uav.metrics import summarize
from policies.dqn import checkpoint
from policies.dqn.agent import DqnPolicy
from policies.dqn.callbacks import Callback
from policies.dqn.checkpoint import BEST_FILENAME, EVAL_LOG

#: the first held-out seed; evaluation i of a set uses EVAL_SEED + i
EVAL_SEED = 7_000_000


class BestSelector(Callback):
    """Periodic held-out evaluations of a training run and its best weights."""

    key = "selection"

    def __init__(self, scenario: Any, predictor: str, every: int, episodes: int, slots: int, run_dir: Path, n_inputs: int,
                 simultaneous: bool = False):
        self.scenario, self.predictor, self.simultaneous = scenario, predictor, simultaneous
        self.every, self.episodes, self.slots = int(every), int(episodes), int(slots)
        self.run_dir, self.n_inputs = Path(run_dir), int(n_inputs)
        self.history: list[list[float]] = []  # [step, score, ergodic AoI, regret]
        self.best_score = -math.inf
        self.best_step = -1
        self.best_payload: dict | None = None  # what best.pt holds; kept in the checkpoint too

    def due(self, step: int, final: bool = False) -> bool:
        last = int(self.history[-1][0]) if self.history else 0
        if final:
            return last != step
        return step >= (last // self.every + 1) * self.every

    def on_episode_end(self, step: int, q, meta, total: int) -> None:
        if self.due(step) and step < total:
            self.evaluate(q, step, meta(False))

    def on_finish(self, step: int, q, meta) -> None:
        if self.due(step, final=True):
            self.evaluate(q, step, meta(True))

    def evaluate(self, q, step: int, meta: dict) -> float:
        """Score the current weights of ``q``; keep them in ``best.pt`` if they are the best so far."""
        policy = DqnPolicy(q, self.n_inputs, self.predictor, str(self.run_dir), simultaneous=self.simultaneous)
        seeds = [EVAL_SEED + i for i in range(self.episodes)]  # in lockstep: one forward pass per UAV turn
        runs = [summarize(r) for r in simulate_many(self.scenario, policy, self.slots, seeds, predictor=self.predictor)]
        q.train()  # DqnPolicy put the module in eval mode (no layer here depends on it)
        score = sum(r["mean_reward"] for r in runs) / len(runs)
        aoi = sum(r["ergodic_age"] for r in runs) / len(runs)
        regret = sum(r["accumulative_regret"] for r in runs) / len(runs)
        self.history.append([step, score, aoi, regret])
        if score > self.best_score:
            self.best_score, self.best_step = score, step
            weights = {k: v.detach().clone() for k, v in q.state_dict().items()}
            self.best_payload = {**meta, "q": weights, "best_score": score, "best_step": step}
            checkpoint.save(self.run_dir, self.best_payload, BEST_FILENAME)
        self._write_log()
        return score

    def _write_log(self) -> None:
        lines = ["step,score,ergodic_age,accumulative_regret,best"]
        lines += [f"{int(s)},{sc!r},{a!r},{r!r},{int(int(s) == self.best_step)}" for s, sc, a, r in self.history]
        atomic_write_text(self.run_dir / EVAL_LOG, "\n".join(lines) + "\n")

    def state_dict(self) -> dict:
        return {"history": [list(map(float, h)) for h in self.history], "best_score": float(self.best_score),
                "best_step": int(self.best_step), "best": self.best_payload}

    def load_state_dict(self, state: dict) -> None:
        """Back to a checkpoint: eval.csv and best.pt are rewritten to what it knew (a killed run may
        have evaluated, and written both, after its last checkpoint; the resumed run redoes that)."""
        self.history = [list(h) for h in state["history"]]
        self.best_score, self.best_step = float(state["best_score"]), int(state["best_step"])
        self.best_payload = state.get("best")
        if self.best_payload is None:
            (self.run_dir / BEST_FILENAME).unlink(missing_ok=True)
        else:
            checkpoint.save(self.run_dir, self.best_payload, BEST_FILENAME)
        self._write_log()
