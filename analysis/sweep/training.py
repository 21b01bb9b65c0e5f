"""Learned policies in a sweep: ``drl@P`` is an agent trained on each run's own resolved scenario.

::

    policies = ["random", "greedy", "drl@fa", "drl-vdn@fa"]
    [train]                      # optional; how the agents are trained
    recipe = "tuned"             # default: the default recipe (`desim-uav train`'s)
    steps = 20000                # environment steps per agent (default 40000, as `train --steps`)
    seeds = [0, 1, 2]            # training seeds (default [0]): one agent per seed and scenario variant
    update.learning_rate = 1e-3  # any other DQN setting by its path, as `train --set` takes it
    eval = "none"                # a group switched off (demo, eval)

An agent is a pure function of (resolved scenario, predictor, DQN settings
with its seed): its id is a hash of them (:func:`agent_id`), so every vary
point, predictor and training seed has its own, and an unchanged one is never
trained again. Its evaluations are runs like any other, whose id also hashes
the agent's id. The family before ``@`` picks the learner (:data:`FAMILIES`): ``drl`` the paper's central
one, ``drl-ind`` independent DQN, ``drl-vdn`` value decomposition (policies/dqn/team.py). Nothing here
imports torch.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

from desim_uav import checks
from desim_uav.errors import DesimError, show_value

#: the policy name of a learned policy in a spec: ``drl@P`` for a predictor P
LEARNED = "drl"
#: the learned families, ``FAMILY@P``, and the DQN learner each trains (``DqnConfig.learner``)
FAMILIES = {"drl": "central", "drl-ind": "independent", "drl-vdn": "vdn"}
TRAIN_KEYS = ("recipe", "steps", "seeds")
#: DQN settings that the [train] table names otherwise
RENAMED = {"total_timesteps": "steps", "seed": "seeds", "learner": "the policy's family (drl, drl-ind, drl-vdn)"}
#: training seeds when [train] gives none
DEFAULT_SEEDS = (0,)
#: the rules of ``[train]``'s own keys (:mod:`desim_uav.checks`)
STEPS = checks.Rule("whole", 1, 2**31 - 1, "environment steps per agent, a 32-bit integer")


def is_learned(policy: str) -> bool:
    """``drl@fa``, ``drl-vdn@lstm`` and friends (never a run folder or a registry name)."""
    return policy.partition("@")[0] in FAMILIES


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def agent_id(scenario_toml: str, predictor: str, config: dict[str, Any]) -> str:
    """16 hex digits of sha256 over what decides the agent (the config holds its seed and steps)."""
    doc = {"scenario": scenario_toml, "predictor": predictor, "config": config}
    return hashlib.sha256(_canonical(doc).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class TrainSettings:
    """A validated ``[train]`` table."""

    recipe: str = "tuned"
    steps: int | None = None  #: None: the DqnConfig default
    seeds: tuple[int, ...] = DEFAULT_SEEDS
    settings: dict[str, Any] = field(default_factory=dict)  #: the other DQN settings, by their paths

    def config(self, seed: int, learner: str = "central") -> dict[str, Any]:
        """The DqnConfig of the agent ``learner`` trains with ``seed``, as a plain dict."""
        from policies.dqn.config import DqnConfig

        extra = {"seed": seed, "learner": learner}
        if self.steps is not None:
            extra["total_timesteps"] = self.steps
        return DqnConfig.from_settings(self.recipe, {**self.settings, **extra}).to_dict()

    def data(self) -> dict[str, Any]:
        """What the spec's hash covers."""
        return {"recipe": self.recipe, "steps": self.steps, "seeds": list(self.seeds), "settings": self.settings}


def parse_train(value: Any, errors: list[str], families: tuple[str, ...] = (LEARNED,)) -> TrainSettings:
    """Check a ``[train]`` table for the learned ``families`` of the spec (every problem goes to ``errors``,
    prefixed ``train.``)."""
    from policies.dqn.config import RECIPES

    if value is None:
        return TrainSettings()
    if not isinstance(value, dict):
        errors.append(f"train: expected a table of DQN settings ([train] recipe = ..., steps = ..., seeds = [...]), "
                      f"got {show_value(value)}")
        return TrainSettings()
    recipe = value.get("recipe", "tuned")
    ok = True
    if recipe not in RECIPES:
        errors.append(f"train.recipe: expected one of {', '.join(RECIPES)}, got {show_value(recipe)}")
        recipe, ok = "tuned", False
    report = checks.Report()
    steps = value.get("steps")
    if steps is not None and not report.check("train.steps", STEPS, steps):
        steps, ok = None, False
    seeds = value.get("seeds", list(DEFAULT_SEEDS))
    if not report.check_list("train.seeds", checks.SEED, seeds, "training seeds"):
        seeds, ok = list(DEFAULT_SEEDS), False
    errors.extend(report.errors)
    from policies.dqn.config import flatten

    settings = {}
    for k, v in flatten({k: v for k, v in value.items() if k not in TRAIN_KEYS}).items():
        if k in RENAMED:
            errors.append(f"train.{k}: set by {RENAMED[k]}" if k == "learner" else f"train.{k}: set it as train.{RENAMED[k]}")
            ok = False
        else:
            settings[k] = None if v == "none" else list(v) if isinstance(v, (list, tuple)) else v
    out = TrainSettings(recipe, steps, tuple(seeds), settings)
    if ok:
        from policies.dqn.config import ConfigError

        by_line: dict[str, list[str]] = {}  # each problem, and the families whose learner has it
        fams = list(dict.fromkeys(families))
        for family in fams:
            try:
                out.config(seeds[0], FAMILIES[family])
            except ConfigError as exc:  # DqnConfig's own checks, each "path: problem", unknown names with did-you-mean
                for line in exc.errors:
                    by_line.setdefault(f"train.{line}", []).append(family)
            except DesimError as exc:
                by_line.setdefault(f"train: {exc}", []).append(family)
        errors.extend(line if len(who) == len(fams) else f"{line} (for {', '.join(who)})" for line, who in by_line.items())
    return out


@dataclass(frozen=True)
class AgentSpec:
    """One training: a DQN on ``scenario_toml`` with ``predictor`` and ``config``."""

    agent_id: str
    policy: str  #: the spec's name for it, e.g. ``drl@fa``
    predictor: str
    train_seed: int
    config: dict[str, Any]
    vary: tuple[tuple[str, Any], ...]
    scenario_toml: str

    @property
    def steps(self) -> int:
        return int(self.config["total_timesteps"])

    def task(self, files: dict[str, bytes]) -> dict[str, Any]:
        """A training task: go on from ``files`` (the agent folder so far, empty at the start)."""
        return {"kind": "train", "agent_id": self.agent_id, "scenario_toml": self.scenario_toml,
                "predictor": self.predictor, "config": self.config, "files": files}


def make_agent(policy: str, scenario_toml: str, vary: tuple[tuple[str, Any], ...], train: TrainSettings,
               seed: int) -> AgentSpec:
    family, _, predictor = policy.partition("@")
    config = train.config(seed, FAMILIES[family])
    return AgentSpec(agent_id(scenario_toml, predictor, config), policy, predictor, seed, config, vary, scenario_toml)
