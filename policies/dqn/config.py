"""DQN settings: a few option groups, each checking itself, none with a field its choice leaves unused.

::

    DqnConfig
      total_timesteps, seed, horizon, checkpoints          the run
      update        Update                                the TD update and its replay memory
      network       MlpNetwork | DeviceNetwork            network.kind = "mlp" | "device"
      exploration   EpisodeDecay | LinearDecay            exploration.schedule = "episode" | "linear"
      demo          Demonstrations | None                 greedy-AoI demonstrations, or none
      eval          HeldOut | None                        held-out selection of the best weights, or none

A setting is named by its path, ``update.learning_rate`` or ``network.width``
(``desim-uav train --set``, a sweep's ``[train]`` table); ``demo = none`` and
``eval = none`` switch a group off, and setting any field of a switched-off
group switches it on with its defaults. Choosing a kind or a schedule starts
that group from the choice's defaults. The defaults are the paper's Table I
(CleanRL's names); :data:`RECIPES` holds the named starting points.
"""

from __future__ import annotations

import difflib
import hashlib
import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from desim_uav.errors import DesimError, show_value

#: the policies that can demonstrate (``demo.policy``, policies/dqn/demo.py)
DEMONSTRATORS = ("greedy",)


class ConfigError(DesimError):
    """Bad DQN settings: one message of every problem, joined by '; ' (``errors``: each on its own)."""

    def __init__(self, errors: list[str]):
        self.errors = list(errors)
        super().__init__("; ".join(self.errors))


# -- the checks every group uses: each appends "path: problem" and says whether the value is good ---------------
_INT32 = 2**31 - 1
_STEPS = "a count of steps, a 32-bit integer"
#: the widest layer and the most layers of a network: a 4096 x 4096 layer has 16.8M weights
MAX_WIDTH, MAX_LAYERS = 4096, 64


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _whole(errors: list[str], path: str, v: Any, lo: int, hi: int, why: str) -> None:
    if not _is_int(v) or v < lo:
        errors.append(f"{path}: expected a whole number >= {lo}, got {show_value(v)}")
    elif v > hi:
        errors.append(f"{path}: expected a whole number <= {hi:,} ({why}), got {show_value(v)}")


def _real(errors: list[str], path: str, v: Any, lo: float, hi: float, lo_open: bool, hi_open: bool, what: str) -> None:
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        errors.append(f"{path}: expected a number, got {show_value(v)}")
    elif not ((lo < v if lo_open else lo <= v) and (v < hi if hi_open else v <= hi)):
        errors.append(f"{path}: expected {what}, got {show_value(v)}")


def _choice(errors: list[str], path: str, v: Any, choices: tuple) -> None:
    if v not in choices:
        errors.append(f"{path}: expected {' or '.join(map(repr, choices))}, got {show_value(v)}")


def _flag(errors: list[str], path: str, v: Any) -> None:
    if not isinstance(v, bool):
        errors.append(f"{path}: expected true or false, got {show_value(v)}")


_UNIT = (0.0, 1.0, False, False, "a value in [0, 1]")
_POSITIVE = (0.0, 1e12, True, False, "a finite value > 0 and <= 1e+12")


# -- the groups ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Update:
    """The TD update of Algorithm 1 (lines 13-15) and its replay memory."""

    learning_rate: float = 4e-4
    """Adam learning rate (Table I: alpha = 0.0004)"""
    lr_schedule: str = "constant"
    """'constant': learning_rate throughout (Table I); 'linear': from learning_rate at the first
    gradient step down to 0 at the last, so the weights settle instead of jittering at the end"""
    gamma: float = 0.99
    """discount factor per slot (Table I): a slot is U environment steps, one per UAV; the steps
    inside a slot are not discounted, the step that completes the slot is (docs/MODEL.md#action-space)"""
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
    reward_scale: float = 1.0
    """rewards are multiplied by this in the TD targets (the optimal policy does not change)"""
    shaping: float = 0.0
    """c of the potential Phi(s) = -c mean_d A_d added as gamma Phi(s') - Phi(s) to the learner's
    rewards (policies/dqn/shaping.py; policy-invariant; not in the paper; 0: off)"""

    def problems(self, path: str) -> list[str]:
        e: list[str] = []
        _real(e, f"{path}.learning_rate", self.learning_rate, 0.0, 1.0, True, True, "a value in (0, 1)")
        _choice(e, f"{path}.lr_schedule", self.lr_schedule, ("constant", "linear"))
        _real(e, f"{path}.gamma", self.gamma, *_UNIT)
        _whole(e, f"{path}.buffer_size", self.buffer_size, 1, 10_000_000,
               "the replay memory is allocated up front, 8 x the state size bytes a transition")
        _whole(e, f"{path}.batch_size", self.batch_size, 1, 65_536, "transitions per gradient step")
        _whole(e, f"{path}.learning_starts", self.learning_starts, 0, _INT32, _STEPS)
        _whole(e, f"{path}.train_frequency", self.train_frequency, 1, _INT32, _STEPS)
        _whole(e, f"{path}.target_network_frequency", self.target_network_frequency, 1, _INT32, _STEPS)
        _real(e, f"{path}.reward_scale", self.reward_scale, *_POSITIVE)
        _real(e, f"{path}.shaping", self.shaping, 0.0, 1e12, False, False, "a finite value >= 0 and <= 1e+12")
        return e


@dataclass(frozen=True)
class MlpNetwork:
    """Table I's MLP on the state vector (``network.kind = "mlp"``)."""

    kind = "mlp"
    hidden: tuple[int, ...] = (64, 128, 128, 64)
    """layer sizes with ReLU (Table I: DQN layers)"""

    def problems(self, path: str) -> list[str]:
        h = self.hidden
        if (isinstance(h, (tuple, list)) and 1 <= len(h) <= MAX_LAYERS
                and all(_is_int(x) and 1 <= x <= MAX_WIDTH for x in h)):
            return []
        return [f"{path}.hidden: expected layer sizes >= 1 and <= {MAX_WIDTH} (at most {MAX_LAYERS} layers), "
                f"got {show_value(h)}"]


@dataclass(frozen=True)
class DeviceNetwork:
    """One shared scorer per device (``network.kind = "device"``; policies/dqn/device_network.py; not in the
    paper; needs sim.fixed_world = true)."""

    kind = "device"
    width: int = 64
    """width of every layer"""
    move_features: bool = False
    """add a term in each (device, move) pair's post-move distances (docs/MODEL.md#move-features)"""
    decompose: bool = False
    """Q as a sum of one part per term of r(t), each trained on its own term (reward decomposition;
    docs/MODEL.md#reward-decomposition)"""

    def problems(self, path: str) -> list[str]:
        e: list[str] = []
        _whole(e, f"{path}.width", self.width, 1, MAX_WIDTH, "the widest layer")
        _flag(e, f"{path}.move_features", self.move_features)
        _flag(e, f"{path}.decompose", self.decompose)
        return e


@dataclass(frozen=True)
class EpisodeDecay:
    """epsilon <- max(end, epsilon x decay) at the end of every episode (Table I; ``exploration.schedule =
    "episode"``)."""

    schedule = "episode"
    start: float = 1.0
    """initial exploration rate"""
    end: float = 0.05
    """floor of the exploration rate"""
    decay: float = 0.995
    """factor per episode (Table I)"""

    def problems(self, path: str) -> list[str]:
        e: list[str] = []
        _real(e, f"{path}.start", self.start, *_UNIT)
        _real(e, f"{path}.end", self.end, *_UNIT)
        _real(e, f"{path}.decay", self.decay, 0.0, 1.0, True, False, "a value in (0, 1]")
        return e + _start_end(path, self)


@dataclass(frozen=True)
class LinearDecay:
    """From start to end over the first ``fraction`` of the steps, per step (CleanRL's; ``exploration.schedule =
    "linear"``), independent of the episode length."""

    schedule = "linear"
    start: float = 1.0
    end: float = 0.05
    fraction: float = 0.5
    """share of the steps over which epsilon falls"""

    def problems(self, path: str) -> list[str]:
        e: list[str] = []
        _real(e, f"{path}.start", self.start, *_UNIT)
        _real(e, f"{path}.end", self.end, *_UNIT)
        _real(e, f"{path}.fraction", self.fraction, 0.0, 1.0, True, False, "a value in (0, 1]")
        return e + _start_end(path, self)


def _start_end(path: str, g) -> list[str]:
    ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (g.start, g.end))
    return [] if not ok or g.end <= g.start else [f"{path}.start, {path}.end: expected 0 <= end <= start <= 1"]


@dataclass(frozen=True)
class Demonstrations:
    """The first ``steps`` steps acted by the demonstrator (fed by the trainer's predictor), kept in the replay
    memory for the whole run, and a large-margin loss pulling Q's greedy action toward theirs (DQfD;
    policies/dqn/demo.py, docs/MODEL.md#demonstrations; not in the paper)."""

    policy: str = "greedy"
    """the demonstrator (greedy-AoI)"""
    steps: int = 20_000
    """environment steps acted by the demonstrator at the start"""
    margin: float = 0.8
    """DQfD's margin l(a_E, a), in the units of Q (rewards x reward_scale)"""
    weight: float = 1.0
    """weight of the large-margin loss beside the TD loss"""

    def problems(self, path: str) -> list[str]:
        e: list[str] = []
        _choice(e, f"{path}.policy", self.policy, DEMONSTRATORS)
        _whole(e, f"{path}.steps", self.steps, 1, _INT32, _STEPS)
        _real(e, f"{path}.margin", self.margin, *_POSITIVE)
        _real(e, f"{path}.weight", self.weight, 0.0, 1e12, False, False, "a finite value >= 0 and <= 1e+12")
        return e


@dataclass(frozen=True)
class HeldOut:
    """Held-out evaluations of the greedy policy; the best weights go to best.pt and the run acts with them
    (policies/dqn/selection.py, docs/MODEL.md#selected-weights; not in the paper)."""

    every: int = 5_000
    """steps between evaluations"""
    episodes: int = 2
    """simulations per evaluation (run side by side)"""
    slots: int = 2000
    """slots per simulation"""

    def problems(self, path: str) -> list[str]:
        e: list[str] = []
        _whole(e, f"{path}.every", self.every, 1, _INT32, _STEPS)
        _whole(e, f"{path}.episodes", self.episodes, 1, 10_000, "simulations per evaluation")
        _whole(e, f"{path}.slots", self.slots, 1, 1_000_000, "a simulation's record is allocated up front")
        return e


#: group name -> (the field that picks a variant, {choice: class}); a group with one class has no such field
_VARIANTS: dict[str, tuple[str | None, dict[str, type]]] = {
    "update": (None, {"": Update}),
    "network": ("kind", {"mlp": MlpNetwork, "device": DeviceNetwork}),
    "exploration": ("schedule", {"episode": EpisodeDecay, "linear": LinearDecay}),
    "demo": (None, {"": Demonstrations}),
    "eval": (None, {"": HeldOut}),
}
#: the groups a setting of ``none`` switches off
OPTIONAL = ("demo", "eval")


@dataclass(frozen=True)
class DqnConfig:
    """Every setting of :func:`policies.dqn.train.train`; defaults: the paper's Table I."""

    total_timesteps: int = 40_000
    """environment steps to train for (one step = one UAV's decision)"""
    seed: int = 0
    """seed of the network, the replay sampling, exploration and the environment"""
    horizon: int = 200
    """slots per training episode"""
    checkpoints: int = 10
    """checkpoints per run (at the first episode end after each 1/checkpoints of the steps) and at the end"""
    update: Update = field(default_factory=Update)
    network: MlpNetwork | DeviceNetwork = field(default_factory=MlpNetwork)
    exploration: EpisodeDecay | LinearDecay = field(default_factory=EpisodeDecay)
    demo: Demonstrations | None = None
    eval: HeldOut | None = None

    def __post_init__(self) -> None:
        e: list[str] = []
        _whole(e, "total_timesteps", self.total_timesteps, 1, _INT32, _STEPS)
        _whole(e, "seed", self.seed, 0, 2**63 - 1, "seeds are 64-bit integers")
        _whole(e, "horizon", self.horizon, 1, 1_000_000, "an episode's record is allocated up front")
        _whole(e, "checkpoints", self.checkpoints, 1, 10_000, "checkpoint files per run")
        for name in _VARIANTS:
            group = getattr(self, name)
            if group is not None:
                e += group.problems(name)
        d = self.demo
        if not e and d is not None and d.steps >= min(self.update.buffer_size, self.total_timesteps):
            e.append(f"demo.steps: {d.steps} demonstration steps need total_timesteps and update.buffer_size "
                     f"above them (now {self.total_timesteps} and {self.update.buffer_size}); raise the steps "
                     f"(--steps) or lower demo.steps (--set demo.steps=N)")
        if e:
            raise ConfigError(e)

    # -- plain data: config.json, checkpoints, sweep tasks -------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Nested plain data; a variant group carries its kind (or schedule); a switched-off group is None."""
        out: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in _VARIANTS}
        for name, (tag, _) in _VARIANTS.items():
            group = getattr(self, name)
            if group is None:
                out[name] = None
                continue
            data = asdict(group)
            if "hidden" in data:
                data["hidden"] = list(data["hidden"])
            out[name] = {tag: getattr(group, tag), **data} if tag else data
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> DqnConfig:
        """The inverse of :meth:`to_dict` (missing keys take their defaults)."""
        return cls.from_recipe("table1", **d)

    @classmethod
    def from_recipe(cls, recipe: str, **settings: Any) -> DqnConfig:
        """A :data:`RECIPES` entry with ``settings`` on top (they win). A group's setting is a mapping of its
        fields (merged into the recipe's; a new kind or schedule starts from that choice's defaults) or, for
        ``demo`` and ``eval``, None (off)."""
        if recipe not in RECIPES:
            raise DesimError(f"recipe: expected one of {', '.join(RECIPES)}, got {recipe!r}")
        return cls.from_settings(recipe, flatten(settings))

    @classmethod
    def from_settings(cls, recipe: str, settings: Mapping[str, Any]) -> DqnConfig:
        """A recipe with settings named by their paths (``{"update.learning_rate": 1e-3, "eval": None}``), as
        ``train --set`` and a sweep's ``[train]`` table give them. Every problem is reported at once."""
        if recipe not in RECIPES:
            raise DesimError(f"recipe: expected one of {', '.join(RECIPES)}, got {recipe!r}")
        errors: list[str] = []
        base = flatten(RECIPES[recipe])
        for name, (tag, variants) in _VARIANTS.items():  # a group switched off, or to another choice, starts afresh
            choice = settings.get(f"{name}.{tag}") if tag else None
            if name in settings or (choice is not None and choice != base.get(f"{name}.{tag}", next(iter(variants)))):
                base = {k: v for k, v in base.items() if not k.startswith(f"{name}.")}
        values = {**base, **settings}
        top = {f.name for f in fields(cls)} - set(_VARIANTS)
        kwargs: dict[str, Any] = {k: values.pop(k) for k in list(values) if k in top}
        for name, (tag, variants) in _VARIANTS.items():
            kwargs[name] = _group(name, tag, variants, values, errors)
        for key in values:
            errors.append(_unknown(key))
        if errors:
            raise ConfigError(errors)
        return cls(**kwargs)

    def digest(self) -> str:
        """A hash of all the settings (a run folder resumes only with the same)."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


def flatten(settings: Mapping[str, Any]) -> dict[str, Any]:
    """``{"update": {"learning_rate": 1e-3}, "eval": None}`` -> ``{"update.learning_rate": 1e-3, "eval": None}``."""
    out: dict[str, Any] = {}
    for k, v in settings.items():
        if k in _VARIANTS and isinstance(v, Mapping):
            tag = _VARIANTS[k][0]
            if tag in v:  # the choice first, so that it starts the group before its fields land
                out[f"{k}.{tag}"] = v[tag]
            out.update({f"{k}.{sub}": x for sub, x in v.items() if sub != tag})
        else:
            out[k] = v
    return out


def _group(name: str, tag: str | None, variants: dict[str, type], values: dict[str, Any], errors: list[str]):
    """Build group ``name`` from the path-named ``values`` (consumed), or None for a switched-off group."""
    prefix = f"{name}."
    mine = {k[len(prefix):]: values.pop(k) for k in list(values) if k.startswith(prefix)}
    if name in values and name not in OPTIONAL:
        given = values.pop(name)
        errors.append(_unknown(name) if name in MOVED else
                      f"{name}: a group of settings, got {show_value(given)}; set its fields as {name}.FIELD=VALUE")
        return None
    off = values.pop(name, "on" if mine or name not in OPTIONAL else None)
    if off is None or off == "none":
        if mine:
            errors.append(f"{name}: switched off (none) and given {', '.join(prefix + k for k in mine)}; keep one")
        return None
    if off != "on":
        errors.append(f"{name}: expected none (off), or its fields as {name}.FIELD=VALUE "
                      f"(e.g. {name}.{fields(variants[next(iter(variants))])[0].name}), got {show_value(off)}")
        return None
    choice = mine.pop(tag, next(iter(variants))) if tag else ""
    if choice not in variants:
        errors.append(f"{name}.{tag}: expected {' or '.join(map(repr, variants))}, got {show_value(choice)}")
        return None
    cls = variants[choice]
    own = {f.name for f in fields(cls)}
    for k in [k for k in mine if k not in own]:
        others = [c for c, v in variants.items() if k in {f.name for f in fields(v)}]
        hint = f"; it belongs to {name}.{tag} = {others[0]!r}" if others else _close(k, own)
        what = f"{name} {tag} {choice!r}" if tag else name
        errors.append(f"{name}.{k}: not a setting of {what} (its settings: {', '.join(sorted(own))}){hint}")
        mine.pop(k)
    if "hidden" in mine and isinstance(mine["hidden"], list):
        mine["hidden"] = tuple(mine["hidden"])
    group = cls(**mine)
    problems = group.problems(name)
    if problems:
        errors.extend(problems)
        return None
    return group


#: one-level setting names and the paths that hold them: such a name is refused with its path
MOVED = {
    **{k: f"update.{k}" for k in ("learning_rate", "lr_schedule", "gamma", "buffer_size", "batch_size",
                                  "learning_starts", "train_frequency", "target_network_frequency", "reward_scale",
                                  "shaping")},
    "network": "network.kind", "hidden": "network.hidden", "device_width": "network.width",
    "move_features": "network.move_features", "decompose": "network.decompose",
    "epsilon_schedule": "exploration.schedule", "start_e": "exploration.start", "end_e": "exploration.end",
    "e_decay": "exploration.decay", "exploration_fraction": "exploration.fraction",
    "demo_steps": "demo.steps", "demo_margin": "demo.margin", "demo_weight": "demo.weight",
    "eval_every": "eval.every", "eval_episodes": "eval.episodes", "eval_slots": "eval.slots",
}


def _unknown(key: str) -> str:
    if key in MOVED:
        return f"{key}: now {MOVED[key]}; write --set {MOVED[key]}=VALUE (in a sweep's [train]: {MOVED[key]} = VALUE)"
    top = [f.name for f in fields(DqnConfig) if f.name not in _VARIANTS]
    paths = top + [f"{g}.{f.name}" for g, (_, vs) in _VARIANTS.items() for v in vs.values() for f in fields(v)]
    return f"{key}: not a DQN setting{_close(key, paths)}; the settings: policies/dqn/config.py"


def _close(key: str, names) -> str:
    near = difflib.get_close_matches(key, sorted(set(names)), n=1)
    return f" (did you mean {near[0]!r}?)" if near else ""


def parse_settings(items: list[str]) -> dict:
    """``["update.learning_rate=1e-3", "network.hidden=64,128", "eval=none"]`` ->
    ``{"update.learning_rate": 0.001, "network.hidden": [64, 128], "eval": None}``."""
    out = {}
    for item in items:
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or not key:
            raise DesimError(f"--set {item!r}: expected PATH=VALUE, e.g. --set update.learning_rate=1e-3")
        try:
            value = json.loads(f"[{text}]") if key.rpartition(".")[2] == "hidden" else json.loads(text)
        except ValueError:
            value = None if text.strip() == "none" else text  # a bare word such as linear; none: a group off
        out[key] = value
    return out


def setting_paths() -> list[str]:
    """Every setting's path, for help texts and did-you-mean."""
    top = [f.name for f in fields(DqnConfig) if f.name not in _VARIANTS]
    out = list(top)
    for g, (tag, vs) in _VARIANTS.items():
        if tag:
            out.append(f"{g}.{tag}")
        out += sorted({f"{g}.{f.name}" for v in vs.values() for f in fields(v)})
    return out


#: Named starting points (``desim-uav train --recipe``; ``tuned`` when none is given); explicit
#: settings override them. 'table1' is the paper's Table I, literally (the defaults).
#: 'tuned' is what learns on our model (docs/MODEL.md#q-network, #recipes, #move-features, #selected-weights, #reward-decomposition, #lr-schedule): rewards scaled by 0.01
#: (the optimal policy is unchanged; Q of order 1 instead of 10^3 under MSE), gamma 0.9 per slot, the
#: per-device network with 'nobody' scored by the same head, the post-move distances, and Q decomposed
#: into one part per term of r(t), CleanRL's per-step epsilon over the first 30 % of the steps, an update
#: every 8 steps on 128 transitions with a learning rate falling linearly from 0.0024 (6x Table I's) to 0,
#: and the best of held-out evaluations every 5 000 steps.
RECIPES: dict[str, dict[str, Any]] = {
    "table1": {},
    "tuned": {
        "update": {"reward_scale": 0.01, "gamma": 0.9, "train_frequency": 8, "batch_size": 128,
                   "learning_rate": 2.4e-3, "lr_schedule": "linear"},
        "network": {"kind": "device", "move_features": True, "decompose": True},
        "exploration": {"schedule": "linear", "fraction": 0.3},
        "eval": {"every": 5_000},
    },
}
#: 'dqfd': 'tuned' plus shaping c = 10 (= 1/(1 - gamma) per slot), and 20k steps of greedy-AoI
#: demonstrations with margin 0.1, then epsilon 0.05 (docs/MODEL.md#reward-shaping, #move-features, #selected-weights, #demonstrations). Not the paper's
#: method: the learner starts from greedy's schedule.
RECIPES["dqfd"] = {
    **RECIPES["tuned"],
    "update": {**RECIPES["tuned"]["update"], "shaping": 10.0},
    "exploration": {**RECIPES["tuned"]["exploration"], "start": 0.05},
    "demo": {"steps": 20_000, "margin": 0.1},
}
