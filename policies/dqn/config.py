"""DQN hyper-parameters (CleanRL's names), defaults from the paper's Table I."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, fields
from typing import Any

from desim_uav.errors import DesimError

#: the policies that can demonstrate (``DqnConfig.demo``, policies/dqn/demo.py)
DEMONSTRATORS = ("none", "greedy")


@dataclass(frozen=True)
class DqnConfig:
    """Every knob of :func:`policies.dqn.train.train`."""

    total_timesteps: int = 40_000
    """environment steps to train for (one step = one UAV's decision)"""
    learning_rate: float = 4e-4
    """Adam learning rate (Table I: alpha = 0.0004)"""
    lr_schedule: str = "constant"
    """'constant': learning_rate throughout (Table I); 'linear': from learning_rate at the first
    gradient step down to 0 at the last, so the weights settle instead of jittering at the end"""
    gamma: float = 0.99
    """discount factor per slot (Table I): a slot is U environment steps, one per UAV; the steps
    inside a slot are not discounted, the step that completes the slot is (docs/MODEL.md L1)"""
    hidden: tuple[int, ...] = (64, 128, 128, 64)
    """MLP layer sizes with ReLU (Table I: DQN layers)"""
    network: str = "mlp"
    """'mlp': Table I's MLP on the state vector; 'device': one shared scorer per device
    (policies/dqn/device_network.py; not in the paper; needs sim.fixed_world = true)"""
    device_width: int = 64
    """width of every layer of the 'device' network (unused by 'mlp')"""
    move_features: bool = False
    """'device' network only: add a term in each (device, move) pair's post-move distances
    (policies/dqn/device_network.py, docs/MODEL.md L18; not in the paper)"""
    decompose: bool = False
    """'device' network only: Q as a sum of one part per term of r(t), each trained on its own term
    (reward decomposition; policies/dqn/device_network.py, docs/MODEL.md L23; not in the paper)"""
    buffer_size: int = 100_000
    """replay memory (Table I)"""
    batch_size: int = 64
    """mini-batch sampled from the replay memory"""
    learning_starts: int = 1_000
    """steps of pure exploration before the first update"""
    train_frequency: int = 4
    """environment steps between gradient updates (the paper does not say; 4 is SB3's default)"""
    target_network_frequency: int = 500
    """O: steps between copies of the estimate network into the target network"""
    start_e: float = 1.0
    """initial exploration rate"""
    end_e: float = 0.05
    """floor of the exploration rate"""
    e_decay: float = 0.995
    """epsilon <- max(end_e, epsilon * e_decay) at the end of every episode (Table I)"""
    epsilon_schedule: str = "episode"
    """'episode': the e_decay rule above (Table I); 'linear': from start_e to end_e over the first
    exploration_fraction of the steps, per step (CleanRL's), independent of the episode length"""
    exploration_fraction: float = 0.5
    """share of the steps over which the 'linear' schedule decays"""
    shaping: float = 0.0
    """c of the potential Phi(s) = -c mean_d A_d added as gamma Phi(s') - Phi(s) to the learner's
    rewards (policies/dqn/shaping.py; policy-invariant; not in the paper; 0: off)"""
    demo: str = "none"
    """'greedy': the first demo_steps steps are acted by the greedy-AoI policy (fed by the trainer's
    predictor), kept in the replay memory for the whole run, and a large-margin loss pulls Q's greedy
    action toward theirs (DQfD; policies/dqn/demo.py, docs/MODEL.md L22; not in the paper); 'none': off"""
    demo_steps: int = 20_000
    """environment steps acted by the demonstrator at the start (unused with demo = 'none')"""
    demo_margin: float = 0.8
    """DQfD's margin l(a_E, a), in the units of Q (rewards x reward_scale)"""
    demo_weight: float = 1.0
    """weight of the large-margin loss beside the TD loss"""
    reward_scale: float = 1.0
    """rewards are multiplied by this in the TD targets (the optimal policy does not change)"""
    horizon: int = 200
    """slots per training episode"""
    seed: int = 0
    """seed of the network, the replay sampling, exploration and the environment"""
    checkpoints: int = 10
    """checkpoints per run (at the first episode end after each 1/checkpoints of the steps) and at the end"""
    eval_every: int = 0
    """steps between held-out evaluations of the greedy policy; the best weights go to best.pt and the
    run acts with them (policies/dqn/selection.py, docs/MODEL.md L20; not in the paper); 0: off"""
    eval_episodes: int = 2
    """simulations per held-out evaluation"""
    eval_slots: int = 2000
    """slots per held-out simulation"""

    def __post_init__(self) -> None:
        errors = []
        for f in ("total_timesteps", "buffer_size", "batch_size", "train_frequency", "target_network_frequency", "horizon", "checkpoints", "device_width",
                  "eval_episodes", "eval_slots"):
            v = getattr(self, f)
            if not isinstance(v, int) or v < 1:
                errors.append(f"{f}: expected a whole number >= 1, got {v!r}")
        if not 0 < self.learning_rate < 1:
            errors.append(f"learning_rate: expected a value in (0, 1), got {self.learning_rate!r}")
        if not 0 <= self.gamma <= 1:
            errors.append(f"gamma: expected a value in [0, 1], got {self.gamma!r}")
        if not (self.reward_scale > 0 and self.reward_scale < float("inf")):
            errors.append(f"reward_scale: expected a finite value > 0, got {self.reward_scale!r}")
        if self.lr_schedule not in ("constant", "linear"):
            errors.append(f"lr_schedule: expected 'constant' or 'linear', got {self.lr_schedule!r}")
        if self.epsilon_schedule not in ("episode", "linear"):
            errors.append(f"epsilon_schedule: expected 'episode' or 'linear', got {self.epsilon_schedule!r}")
        if not 0 < self.exploration_fraction <= 1:
            errors.append(f"exploration_fraction: expected a value in (0, 1], got {self.exploration_fraction!r}")
        if self.network not in ("mlp", "device"):
            errors.append(f"network: expected 'mlp' or 'device', got {self.network!r}")
        for f in ("shaping", "demo_margin", "demo_weight"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                errors.append(f"{f}: expected a number, got {v!r}")
                object.__setattr__(self, f, _default(f))  # so the checks below neither raise nor repeat it
        if not (0 <= self.shaping < float("inf")):
            errors.append(f"shaping: expected a finite value >= 0, got {self.shaping!r}")
        default = _default
        if not self.eval_every and (self.eval_episodes, self.eval_slots) != (default("eval_episodes"), default("eval_slots")):
            errors.append("eval_episodes, eval_slots: only used with eval_every > 0; set eval_every or drop them")
        if isinstance(self.eval_every, bool) or not (isinstance(self.eval_every, int) and self.eval_every >= 0):
            errors.append(f"eval_every: expected a whole number >= 0 (0: off), got {self.eval_every!r}")
        if self.demo not in DEMONSTRATORS:
            errors.append(f"demo: expected {' or '.join(map(repr, DEMONSTRATORS))}, got {self.demo!r}")
        elif self.demo == "none":
            changed = [f for f in ("demo_steps", "demo_margin", "demo_weight") if getattr(self, f) != default(f)]
            if changed:
                errors.append(f"{', '.join(changed)}: only used with demo = 'greedy'; set demo or drop them")
        else:
            room = min(self.buffer_size, self.total_timesteps) if all(
                isinstance(v, int) for v in (self.buffer_size, self.total_timesteps)) else None
            if isinstance(self.demo_steps, bool) or not isinstance(self.demo_steps, int) or self.demo_steps < 1:
                errors.append(f"demo_steps: expected a whole number >= 1, got {self.demo_steps!r}")
            elif room is not None and self.demo_steps >= room:
                errors.append(f"demo_steps: {self.demo_steps} demonstration steps need total_timesteps and buffer_size "
                              f"above them (now {self.total_timesteps} and {self.buffer_size}); raise the steps "
                              f"(--steps) or lower demo_steps (--set demo_steps=N)")
        if not (0 < self.demo_margin < float("inf")):
            errors.append(f"demo_margin: expected a finite value > 0, got {self.demo_margin!r}")
        if not (0 <= self.demo_weight < float("inf")):
            errors.append(f"demo_weight: expected a finite value >= 0, got {self.demo_weight!r}")
        if not isinstance(self.move_features, bool):
            errors.append(f"move_features: expected true or false, got {self.move_features!r}")
        elif self.move_features and self.network != "device":
            errors.append("move_features: needs network = 'device'; set network = 'device' or move_features = false")
        if not isinstance(self.decompose, bool):
            errors.append(f"decompose: expected true or false, got {self.decompose!r}")
        elif self.decompose and self.network != "device":
            errors.append("decompose: needs network = 'device'; set network = 'device' or decompose = false")
        if not 0 < self.e_decay <= 1:
            errors.append(f"e_decay: expected a value in (0, 1], got {self.e_decay!r}")
        if not (isinstance(self.learning_starts, int) and self.learning_starts >= 0):
            errors.append(f"learning_starts: expected a whole number >= 0, got {self.learning_starts!r}")
        if not (self.hidden and all(isinstance(h, int) and h >= 1 for h in self.hidden)):
            errors.append(f"hidden: expected layer sizes >= 1, got {self.hidden!r}")
        if not 0 <= self.end_e <= self.start_e <= 1:
            errors.append("start_e, end_e: expected 0 <= end_e <= start_e <= 1")
        if errors:
            raise DesimError("; ".join(errors))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_recipe(cls, recipe: str, **settings: Any) -> DqnConfig:
        """A :data:`RECIPES` entry with ``settings`` on top (they win)."""
        if recipe not in RECIPES:
            raise DesimError(f"recipe: expected one of {', '.join(RECIPES)}, got {recipe!r}")
        return cls.from_dict({**RECIPES[recipe], **settings})

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DqnConfig:
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise DesimError(f"unknown DQN settings {sorted(unknown)}; known: {', '.join(sorted(names))}")
        d = dict(d)
        if "hidden" in d:
            d["hidden"] = tuple(d["hidden"])
        return cls(**d)

    def digest(self) -> str:
        """A hash of all the settings (a run folder resumes only with the same)."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


def _default(name: str) -> Any:
    """The dataclass default of field ``name`` (one place for the defaults: the field list above)."""
    return DqnConfig.__dataclass_fields__[name].default


#: Named starting points (``desim-uav train --recipe``; ``tuned`` when none is given); explicit
#: settings override them. 'table1' is the paper's Table I, literally (the field defaults).
#: 'tuned' is what learns on our model (docs/MODEL.md L14-L15, L18, L20, L23, L24): rewards scaled by 0.01
#: (the optimal policy is unchanged; Q of order 1 instead of 10^3 under MSE), gamma 0.9 per slot, the
#: per-device network with 'nobody' scored by the same head, the post-move distances, and Q decomposed
#: into one part per term of r(t), CleanRL's per-step epsilon over the first 30 % of the steps, an update
#: every 8 steps on 128 transitions with a learning rate falling linearly from 0.0024 (6x Table I's) to 0, and the best of held-out
#: evaluations every 5 000 steps.
RECIPES: dict[str, dict[str, Any]] = {
    "table1": {},
    "tuned": {"reward_scale": 0.01, "gamma": 0.9, "network": "device", "move_features": True, "decompose": True,
              "epsilon_schedule": "linear", "exploration_fraction": 0.3, "train_frequency": 8, "batch_size": 128,
              "learning_rate": 2.4e-3, "lr_schedule": "linear", "eval_every": 5_000},
}
#: 'dqfd': 'tuned' plus shaping c = 10 (= 1/(1 - gamma) per slot, the role c = 50
#: had under gamma 0.99 per UAV step), and 20k steps of greedy-AoI
#: demonstrations with margin 0.1, then epsilon 0.05 (docs/MODEL.md L17-L22). Not the paper's method:
#: the learner starts from greedy's schedule.
RECIPES["dqfd"] = {**RECIPES["tuned"], "shaping": 10.0, "demo": "greedy",
                   "demo_margin": 0.1, "start_e": 0.05}
