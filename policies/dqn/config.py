"""DQN hyper-parameters (CleanRL's names), defaults from the paper's Table I."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, fields
from typing import Any

from desim_uav.errors import DesimError, show_value

#: the policies that can demonstrate (``DqnConfig.demo``, policies/dqn/demo.py)
DEMONSTRATORS = ("none", "greedy")


class ConfigError(DesimError):
    """Bad DQN settings: one message of every problem, joined by '; ' (``errors``: each on its own)."""

    def __init__(self, errors: list[str]):
        self.errors = list(errors)
        super().__init__("; ".join(self.errors))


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
        # each number in its range first; a bad one is reported once and set to its default, so the checks
        # between settings below neither raise nor repeat it
        errors = []
        for f, (lo, hi, why) in _WHOLE.items():
            v = getattr(self, f)
            if not _is_int(v) or v < lo:
                errors.append(f"{f}: expected a whole number >= {lo}{' (0: off)' if f == 'eval_every' else ''}, "
                              f"got {show_value(v)}")
            elif v > hi:
                errors.append(f"{f}: expected a whole number <= {hi:,} ({why}), got {show_value(v)}")
            else:
                continue
            object.__setattr__(self, f, _default(f))
        for f, (lo, hi, lo_open, hi_open, what) in _REAL.items():
            v = getattr(self, f)
            if not _is_real(v):
                errors.append(f"{f}: expected a number, got {show_value(v)}")
            elif not ((lo < v if lo_open else lo <= v) and (v < hi if hi_open else v <= hi)):
                errors.append(f"{f}: expected {what}, got {show_value(v)}")
            else:
                continue
            object.__setattr__(self, f, _default(f))
        for f, choices in _CHOICES.items():
            v = getattr(self, f)
            if v not in choices:
                errors.append(f"{f}: expected {' or '.join(map(repr, choices))}, got {show_value(v)}")
                object.__setattr__(self, f, _default(f))
        for f in ("move_features", "decompose"):
            if not isinstance(getattr(self, f), bool):
                errors.append(f"{f}: expected true or false, got {show_value(getattr(self, f))}")
                object.__setattr__(self, f, _default(f))
        hidden = self.hidden
        if not (isinstance(hidden, (tuple, list)) and 1 <= len(hidden) <= MAX_LAYERS
                and all(_is_int(h) and 1 <= h <= MAX_WIDTH for h in hidden)):
            errors.append(f"hidden: expected layer sizes >= 1 and <= {MAX_WIDTH} (at most {MAX_LAYERS} layers), "
                          f"got {show_value(hidden)}")

        default = _default
        if not self.eval_every and (self.eval_episodes, self.eval_slots) != (default("eval_episodes"), default("eval_slots")):
            errors.append("eval_episodes, eval_slots: only used with eval_every > 0; set eval_every or drop them")
        if self.demo == "none":
            changed = [f for f in ("demo_steps", "demo_margin", "demo_weight") if getattr(self, f) != default(f)]
            if changed:
                errors.append(f"{', '.join(changed)}: only used with demo = 'greedy'; set demo or drop them")
        elif self.demo_steps >= min(self.buffer_size, self.total_timesteps):
            errors.append(f"demo_steps: {self.demo_steps} demonstration steps need total_timesteps and buffer_size "
                          f"above them (now {self.total_timesteps} and {self.buffer_size}); raise the steps "
                          f"(--steps) or lower demo_steps (--set demo_steps=N)")
        if self.move_features and self.network != "device":
            errors.append("move_features: needs network = 'device'; set network = 'device' or move_features = false")
        if self.decompose and self.network != "device":
            errors.append("decompose: needs network = 'device'; set network = 'device' or decompose = false")
        if not self.end_e <= self.start_e:
            errors.append("start_e, end_e: expected 0 <= end_e <= start_e <= 1")
        if errors:
            raise ConfigError(errors)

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
        if isinstance(d.get("hidden"), list):
            d["hidden"] = tuple(d["hidden"])
        return cls(**d)

    def digest(self) -> str:
        """A hash of all the settings (a run folder resumes only with the same)."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_real(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


_INT32 = 2**31 - 1
_STEPS = "a count of steps, a 32-bit integer"
#: the widest layer and the most layers of a network (hidden, device_width): a 4096 x 4096 layer has 16.8M weights
MAX_WIDTH, MAX_LAYERS = 4096, 64
#: whole-number settings: name -> (lo, hi, what hi stands for)
_WHOLE: dict[str, tuple[int, int, str]] = {
    "total_timesteps": (1, _INT32, _STEPS),
    "buffer_size": (1, 10_000_000, "the replay memory is allocated up front, 8 x the state size bytes a transition"),
    "batch_size": (1, 65_536, "transitions per gradient step"),
    "learning_starts": (0, _INT32, _STEPS),
    "train_frequency": (1, _INT32, _STEPS),
    "target_network_frequency": (1, _INT32, _STEPS),
    "device_width": (1, MAX_WIDTH, "the widest layer"),
    "demo_steps": (1, _INT32, _STEPS),
    "horizon": (1, 1_000_000, "an episode's record is allocated up front"),
    "seed": (0, 2**63 - 1, "seeds are 64-bit integers"),
    "checkpoints": (1, 10_000, "checkpoint files per run"),
    "eval_every": (0, _INT32, _STEPS),
    "eval_episodes": (1, 10_000, "simulations per evaluation"),
    "eval_slots": (1, 1_000_000, "a simulation's record is allocated up front"),
}
#: real settings: name -> (lo, hi, lo excluded, hi excluded, the range in words)
_REAL: dict[str, tuple[float, float, bool, bool, str]] = {
    "learning_rate": (0.0, 1.0, True, True, "a value in (0, 1)"),
    "gamma": (0.0, 1.0, False, False, "a value in [0, 1]"),
    "start_e": (0.0, 1.0, False, False, "a value in [0, 1]"),
    "end_e": (0.0, 1.0, False, False, "a value in [0, 1]"),
    "e_decay": (0.0, 1.0, True, False, "a value in (0, 1]"),
    "exploration_fraction": (0.0, 1.0, True, False, "a value in (0, 1]"),
    "shaping": (0.0, 1e12, False, False, "a finite value >= 0 and <= 1e+12"),
    "demo_margin": (0.0, 1e12, True, False, "a finite value > 0 and <= 1e+12"),
    "demo_weight": (0.0, 1e12, False, False, "a finite value >= 0 and <= 1e+12"),
    "reward_scale": (0.0, 1e12, True, False, "a finite value > 0 and <= 1e+12"),
}
_CHOICES: dict[str, tuple[str, ...]] = {
    "lr_schedule": ("constant", "linear"),
    "network": ("mlp", "device"),
    "epsilon_schedule": ("episode", "linear"),
    "demo": DEMONSTRATORS,
}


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
