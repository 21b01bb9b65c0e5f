"""DQN settings: a few option groups, each checking itself, none with a field its choice leaves unused.

::

    DqnConfig
      total_timesteps, seed, horizon, checkpoints          the run
      learner                                             "central" | "independent" | "vdn"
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

from desim_uav import checks
from desim_uav.errors import DesimError, show_value

#: the policies that can demonstrate (``demo.policy``, policies/dqn/demo.py)
DEMONSTRATORS = ("greedy",)
#: ``DqnConfig.learner``: the paper's central learner, and the two decentralised ones (policies/dqn/team.py)
LEARNERS = ("central", "independent", "vdn")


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


_PROBABILITY = "a value in [0, 1]"
_WEIGHT = "a finite weight"


class _Group:
    """What every option group shares: its problems are its fields' rules (:mod:`desim_uav.checks`), then
    :meth:`_relations` between fields that passed them."""

    def problems(self, path: str) -> list[str]:
        report = checks.walk(self, path)
        return report.errors or self._relations(path)

    def _relations(self, path: str) -> list[str]:
        return []


# -- the groups ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Update(_Group):
    """The TD update of Algorithm 1 (lines 13-15) and its replay memory."""

    learning_rate: float = field(default=4e-4, metadata=checks.real(0.0, 1.0, "a step size", lo_open=True, hi_open=True))
    """Adam learning rate (Table I: alpha = 0.0004)"""
    lr_schedule: str = field(default="constant", metadata=checks.choice("constant", "linear"))
    """'constant': learning_rate throughout (Table I); 'linear': from learning_rate at the first
    gradient step down to 0 at the last, so the weights settle instead of jittering at the end"""
    gamma: float = field(default=0.99, metadata=checks.real(0.0, 1.0, "a discount factor"))
    """discount factor per slot (Table I): a slot is U environment steps, one per UAV; the steps
    inside a slot are not discounted, the step that completes the slot is (docs/MODEL.md#action-space)"""
    buffer_size: int = field(default=100_000, metadata=checks.whole(
        1, 10_000_000, "the replay memory is allocated up front, 8 x the state size bytes a transition"))
    """replay memory (Table I)"""
    batch_size: int = field(default=64, metadata=checks.whole(1, 65_536, "transitions per gradient step"))
    """mini-batch sampled from the replay memory"""
    learning_starts: int = field(default=1_000, metadata=checks.whole(0, _INT32, _STEPS))
    """steps of pure exploration before the first update"""
    train_frequency: int = field(default=4, metadata=checks.whole(1, _INT32, _STEPS))
    """environment steps between gradient updates (the paper does not say; 4 is SB3's default)"""
    target_network_frequency: int = field(default=500, metadata=checks.whole(1, _INT32, _STEPS))
    """O: steps between copies of the estimate network into the target network"""
    reward_scale: float = field(default=1.0, metadata=checks.real(0.0, 1e12, _WEIGHT, lo_open=True))
    """rewards are multiplied by this in the TD targets (the optimal policy does not change)"""
    shaping: float = field(default=0.0, metadata=checks.real(0.0, 1e12, _WEIGHT))
    """c of the potential Phi(s) = -c mean_d A_d added as gamma Phi(s') - Phi(s) to the learner's
    rewards (policies/dqn/shaping.py; policy-invariant; not in the paper; 0: off)"""


@dataclass(frozen=True)
class MlpNetwork(_Group):
    """Table I's MLP on the state vector (``network.kind = "mlp"``)."""

    kind = "mlp"
    hidden: tuple[int, ...] = field(default=(64, 128, 128, 64), metadata=checks.sizes(1, MAX_WIDTH, MAX_LAYERS))
    """layer sizes with ReLU (Table I: DQN layers)"""


@dataclass(frozen=True)
class DeviceNetwork(_Group):
    """One shared scorer per device (``network.kind = "device"``; policies/dqn/device_network.py; not in the
    paper; needs sim.fixed_world = true)."""

    kind = "device"
    width: int = field(default=64, metadata=checks.whole(1, MAX_WIDTH, "the widest layer"))
    """width of every layer"""
    move_features: bool = field(default=False, metadata=checks.flag())
    """add a term in each (device, move) pair's post-move distances (docs/MODEL.md#move-features)"""
    decompose: bool = field(default=False, metadata=checks.flag())
    """Q as a sum of one part per term of r(t), each trained on its own term (reward decomposition;
    docs/MODEL.md#reward-decomposition)"""


@dataclass(frozen=True)
class EpisodeDecay(_Group):
    """epsilon <- max(end, epsilon x decay) at the end of every episode (Table I; ``exploration.schedule =
    "episode"``)."""

    schedule = "episode"
    start: float = field(default=1.0, metadata=checks.real(0.0, 1.0, _PROBABILITY))
    """initial exploration rate"""
    end: float = field(default=0.05, metadata=checks.real(0.0, 1.0, _PROBABILITY))
    """floor of the exploration rate"""
    decay: float = field(default=0.995, metadata=checks.real(0.0, 1.0, "a factor per episode", lo_open=True))
    """factor per episode (Table I)"""

    def _relations(self, path: str) -> list[str]:
        return _start_end(path, self)


@dataclass(frozen=True)
class LinearDecay(_Group):
    """From start to end over the first ``fraction`` of the steps, per step (CleanRL's; ``exploration.schedule =
    "linear"``), independent of the episode length."""

    schedule = "linear"
    start: float = field(default=1.0, metadata=checks.real(0.0, 1.0, _PROBABILITY))
    end: float = field(default=0.05, metadata=checks.real(0.0, 1.0, _PROBABILITY))
    fraction: float = field(default=0.5, metadata=checks.real(0.0, 1.0, "a share of the steps", lo_open=True))
    """share of the steps over which epsilon falls"""

    def _relations(self, path: str) -> list[str]:
        return _start_end(path, self)



def _start_end(path: str, g) -> list[str]:
    return [] if g.end <= g.start else [f"{path}.start, {path}.end: expected 0 <= end <= start <= 1"]


@dataclass(frozen=True)
class Demonstrations(_Group):
    """The first ``steps`` steps acted by the demonstrator (fed by the trainer's predictor), kept in the replay
    memory for the whole run, and a large-margin loss pulling Q's greedy action toward theirs (DQfD;
    policies/dqn/demo.py, docs/MODEL.md#demonstrations; not in the paper)."""

    policy: str = field(default="greedy", metadata=checks.choice(*DEMONSTRATORS))
    """the demonstrator (greedy-AoI)"""
    steps: int = field(default=20_000, metadata=checks.whole(1, _INT32, _STEPS))
    """environment steps acted by the demonstrator at the start"""
    margin: float = field(default=0.8, metadata=checks.real(0.0, 1e12, _WEIGHT, lo_open=True))
    """DQfD's margin l(a_E, a), in the units of Q (rewards x reward_scale)"""
    weight: float = field(default=1.0, metadata=checks.real(0.0, 1e12, _WEIGHT))
    """weight of the large-margin loss beside the TD loss"""


@dataclass(frozen=True)
class HeldOut(_Group):
    """Held-out evaluations of the greedy policy; the best weights go to best.pt and the run acts with them
    (policies/dqn/selection.py, docs/MODEL.md#selected-weights; not in the paper)."""

    every: int = field(default=5_000, metadata=checks.whole(1, _INT32, _STEPS))
    """steps between evaluations"""
    episodes: int = field(default=2, metadata=checks.whole(1, 10_000, "simulations per evaluation"))
    """simulations per evaluation (run side by side)"""
    slots: int = field(default=2000, metadata=checks.whole(
        1, 1_000_000, "a simulation's record is allocated up front"))
    """slots per simulation"""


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

    total_timesteps: int = field(default=40_000, metadata=checks.whole(1, _INT32, _STEPS))
    """environment steps to train for (one step = one UAV's decision)"""
    seed: int = field(default=0, metadata={"rule": checks.SEED})
    """seed of the network, the replay sampling, exploration and the environment"""
    horizon: int = field(default=200, metadata=checks.whole(
        1, 1_000_000, "an episode's record is allocated up front"))
    """slots per training episode"""
    checkpoints: int = field(default=10, metadata=checks.whole(1, 10_000, "checkpoint files per run"))
    """checkpoints per run (at the first episode end after each 1/checkpoints of the steps) and at the end"""
    learner: str = field(default="central", metadata=checks.choice(*LEARNERS))
    """who decides (policies/dqn/team.py, docs/MODEL.md#learners): "central", one network deciding for the UAVs
    one after another (the paper's); "independent", every UAV at once on the parallel env, one shared network
    fed its own id, each UAV's transition on the team reward; "vdn", the same acting, trained on the team's Q as
    the sum of the UAVs' Qs (value decomposition)"""
    update: Update = field(default_factory=Update)
    network: MlpNetwork | DeviceNetwork = field(default_factory=MlpNetwork)
    exploration: EpisodeDecay | LinearDecay = field(default_factory=EpisodeDecay)
    demo: Demonstrations | None = None
    eval: HeldOut | None = None

    def __post_init__(self) -> None:
        e = checks.walk(self, nested=False).errors  # the top-level settings' rules; each group checks its own
        for name in _VARIANTS:
            group = getattr(self, name)
            if group is not None:
                e += group.problems(name)
        d = self.demo
        if not e and d is not None and d.steps >= min(self.update.buffer_size, self.total_timesteps):
            e.append(f"demo.steps: {d.steps} demonstration steps need total_timesteps and update.buffer_size "
                     f"above them (now {self.total_timesteps} and {self.update.buffer_size}); raise the steps "
                     f"(--steps) or lower demo.steps (--set demo.steps=N)")
        if not e and d is not None and self.learner != "central":
            e.append(f"demo: greedy demonstrations act one UAV after another, the central learner's way; with "
                     f"learner = {self.learner!r} set demo = none")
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
        errors.append(f"{name}.{tag}: {checks.problem(checks.Rule('choice', choices=tuple(variants)), choice)}")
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
