"""The sweep spec: a TOML file naming a scenario, policies, seeds, slots and the keys to vary.

::

    scenario = "paper"                 # a preset, or a .toml path relative to this file
    policies = ["random", "greedy@fa"] # anything `desim-uav simulate --policy` accepts
    seeds = [0, 1, 2]
    slots = 2000
    warmup = 0                         # optional (default: the scenario's sim.warmup)
    [vary]                             # optional: the Cartesian product of these lists
    "devices.count" = [10, 20, 40]
    "uav.count" = [1, 2]
    [train]                            # optional: how the agents of drl@P policies train
    steps = 20000                      # (analysis/sweep/training.py)
    seeds = [0, 1]

:func:`load_spec` checks everything and reports every problem at once, each
prefixed by its field path, in one :class:`~desim_uav.errors.ScenarioError`
(the CLI prints one line per problem and exits 2). :func:`expand` turns a
spec into its runs; a run's id is a hash of its content (resolved scenario,
policy, seed, slots, warm-up, and the agent's id for a learned policy), so
neither order nor backend can change it.
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from analysis.sweep.training import (
    FAMILIES,
    LEARNED,
    AgentSpec,
    TrainSettings,
    is_learned,
    make_agent,
    parse_train,
)
from desim_uav import checks
from desim_uav.errors import DesimError, ScenarioError, show_value
from desim_uav.scenario import SECTIONS, dump_toml, load_scenario
from desim_uav.scenario.schema import MAX_WHOLE
from desim_uav.scenario.validate import record_error

KEYS = ("scenario", "policies", "seeds", "slots", "warmup", "vary", "train")
#: the rules of the spec's plain keys (:mod:`desim_uav.checks`); ``seeds`` holds distinct seeds
RULES = {
    "seeds": checks.SEED,
    "slots": checks.Rule("whole", 1, MAX_WHOLE, "a run's length"),
    "warmup": checks.Rule("whole", 0, MAX_WHOLE, "slots left out of the metrics"),
}
#: at most this many failing vary combinations are listed (then a count of the rest)
MAX_COMBO_ERRORS = 10


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep spec.

    ``data`` is the spec as parsed (JSON-safe); ``scenario_toml`` the base
    scenario fully resolved (:func:`~desim_uav.scenario.dump_toml`);
    ``policy_args`` the policy specs as :func:`analysis.experiment.run_replications`
    takes them (a run folder resolved against the spec's folder).
    """

    data: dict[str, Any]
    scenario_toml: str
    policies: tuple[str, ...]
    policy_args: tuple[str, ...]
    seeds: tuple[int, ...]
    slots: int
    warmup: int | None
    vary: tuple[tuple[str, tuple[Any, ...]], ...]
    train: TrainSettings | None = None  #: with a drl@P policy only

    @property
    def vary_keys(self) -> tuple[str, ...]:
        return tuple(k for k, _ in self.vary)

    @property
    def hash(self) -> str:
        """sha256 of what decides the results: the resolved scenario and every list of the spec."""
        doc = {
            "scenario_toml": self.scenario_toml,
            "policies": list(self.policies),
            "seeds": list(self.seeds),
            "slots": self.slots,
            "warmup": self.warmup,
            "vary": [[k, list(v)] for k, v in self.vary],
        }
        if self.train is not None:  # (absent otherwise, so a spec without learned policies keeps its hash)
            doc["train"] = self.train.data()
        return hashlib.sha256(_canonical(doc).encode()).hexdigest()


@dataclass(frozen=True)
class RunSpec:
    """One run: a pure function of (resolved scenario, policy, seed, slots, warm-up)."""

    run_id: str
    index: int  #: position in the product (vary values outermost, then policy, then seed)
    policy: str  #: as written in the spec
    policy_arg: str  #: as passed to run_replications
    seed: int
    slots: int
    warmup: int | None
    vary: tuple[tuple[str, Any], ...]
    scenario_toml: str
    agent: AgentSpec | None = None  #: the agent a learned policy's run evaluates

    @property
    def agent_id(self) -> str | None:
        return self.agent.agent_id if self.agent else None

    @property
    def train_seed(self) -> int | None:
        return self.agent.train_seed if self.agent else None

    def task(self, agent_files: dict[str, bytes] | None = None) -> dict[str, Any]:
        """The plain dict a worker needs (picklable, no paths but a run folder's); a learned policy's run
        carries its agent's weights, ``agent_files`` (:meth:`analysis.sweep.agents.AgentStore.policy_files`)."""
        return {
            "kind": "run",
            "agent_files": agent_files,
            "run_id": self.run_id,
            "scenario_toml": self.scenario_toml,
            "policy": self.policy,
            "policy_arg": self.policy_arg,
            "seed": self.seed,
            "slots": self.slots,
            "warmup": self.warmup,
        }


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def run_id(scenario_toml: str, policy: str, seed: int, slots: int, warmup: int | None,
           agent: str | None = None) -> str:
    """16 hex digits of sha256 over the run's content (a learned policy's: with its agent's id)."""
    doc = {"scenario": scenario_toml, "policy": policy, "seed": seed, "slots": slots, "warmup": warmup}
    if agent is not None:
        doc["agent"] = agent
    return hashlib.sha256(_canonical(doc).encode()).hexdigest()[:16]


def _suggest(key: str, known) -> str:
    close = difflib.get_close_matches(key, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def scenario_keys() -> list[str]:
    """Every dotted key a scenario has (``seed`` and ``section.field``)."""
    return ["seed"] + [f"{sec}.{f.name}" for sec, cls in SECTIONS.items() for f in fields(cls)]


def _json_safe(x: Any) -> bool:
    if isinstance(x, bool | int | str):
        return True
    if isinstance(x, float):
        return math.isfinite(x)
    if isinstance(x, list):
        return all(_json_safe(v) for v in x)
    return False


def read_spec_file(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    if not p.is_file():
        raise DesimError(f"sweep spec {str(p)!r} does not exist; give a .toml spec file")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise DesimError(f"{p}: not valid TOML ({exc}); fix the syntax") from None
    except UnicodeDecodeError:
        raise DesimError(f"{p}: not a UTF-8 text file; give a TOML sweep spec") from None
    except ValueError:  # Python refuses to read a whole number of more than 4300 digits
        raise DesimError(f"{p}: a number has more digits than Python reads (4300); write a smaller one") from None


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a spec file; every problem is reported at once."""
    return parse_spec(read_spec_file(path), Path(path).resolve().parent)


def parse_spec(data: dict[str, Any], folder: Path) -> SweepSpec:
    """Validate a parsed spec; relative paths (scenario, run folders) resolve against ``folder``."""
    report = checks.Report()
    errors = report.errors
    for k in data:
        if k not in KEYS:
            errors.append(f"{k}: unknown key{_suggest(k, KEYS)}; a spec has {', '.join(KEYS)}")
    for k in ("scenario", "policies", "seeds", "slots"):
        if k not in data:
            errors.append(f"{k}: missing; a spec needs scenario, policies, seeds and slots")

    base = _check_scenario(data.get("scenario"), folder, errors) if "scenario" in data else None
    policies, policy_args = _check_policies(data.get("policies"), folder, errors)
    seeds = data.get("seeds")
    seeds = tuple(seeds) if "seeds" in data and report.check_list("seeds", RULES["seeds"], seeds, "seeds") else ()
    slots = data.get("slots")
    if "slots" in data and not report.check("slots", RULES["slots"], slots):
        slots = None
    warmup = data.get("warmup")
    if warmup is not None and report.check("warmup", RULES["warmup"], warmup) and checks.is_whole(slots) and warmup >= slots:
        report.err("warmup", f"{warmup} must be smaller than slots ({slots})")
    vary = _check_vary(data.get("vary", {}), errors)
    learned = [p for p in policies if is_learned(p)]
    train = parse_train(data.get("train"), errors, tuple(p.partition("@")[0] for p in learned)) if learned else None
    if "train" in data and not learned and policies:
        errors.append(f"train: no {LEARNED}@P policy in policies uses it; add one (e.g. '{LEARNED}@fa') or drop [train]")
    if base is not None and checks.is_whole(slots):
        uavs = [base.uav.count] + [u for k, vals in vary if k == "uav.count" for u in vals if checks.is_whole(u)]
        too_long = record_error(slots, max(uavs))
        if too_long:
            errors.append(f"slots: {too_long}")
    if base is not None and vary:  # the vary entries that passed their own checks, whatever else failed
        _check_combinations(base, vary, errors)
    if base is not None and not errors:
        _check_trained_shapes(base, vary, policies, policy_args, train, errors)
    if errors:
        raise ScenarioError(errors)
    return SweepSpec(
        data=data,
        scenario_toml=dump_toml(base, with_docs=False),
        policies=policies,
        policy_args=policy_args,
        seeds=seeds,
        slots=slots,
        warmup=warmup,
        vary=vary,
        train=train,
    )


def _check_scenario(value: Any, folder: Path, errors: list[str]):
    from desim_uav.scenario import preset_names

    if not isinstance(value, str) or not value:
        errors.append(f"scenario: expected a preset name or a .toml path, got {value!r}")
        return None
    source = value if value in preset_names() else str(folder / value)
    try:
        return load_scenario(source)
    except DesimError as exc:
        errors.extend(f"scenario {value!r}: {line}" for line in exc.lines())
        return None


def _check_policies(value: Any, folder: Path, errors: list[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    from desim_uav.prediction import predictor_names
    from policies import policy_names
    from policies.registry import SB3_PREFIX, parse_policy_spec, policy_class

    if value is None:
        return (), ()
    if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
        errors.append(f"policies: expected a non-empty list of policy specs such as ['random', 'greedy@fa'], got {value!r}")
        return (), ()
    args = []
    for i, spec in enumerate(value):
        name, pred = parse_policy_spec(spec)
        arg = spec
        if name in FAMILIES:  # an agent trained per scenario variant ([train], analysis/sweep/training.py)
            if pred is None:
                errors.append(f"policies[{i}]: {name} needs a predictor: {name}@fa, {name}@lstm, "
                              f"{name}@bayes or {name}@genie")
        elif name.startswith(SB3_PREFIX):  # a Stable-Baselines3 model file, relative to the spec's folder
            model = folder / name[len(SB3_PREFIX):]
            if model.is_file():
                arg = SB3_PREFIX + str(model) + (f"@{pred}" if pred else "")
            else:
                errors.append(f"policies[{i}]: {str(model)!r} does not exist; give the .zip that model.save() wrote")
        elif name not in policy_names() and ":" in name:  # module:Class, imported here to check it
            try:
                policy_class(name)
            except DesimError as exc:
                errors.append(f"policies[{i}]: {exc}")
        elif name not in policy_names():
            run_dir = folder / name
            if run_dir.is_dir():
                arg = str(run_dir) + (f"@{pred}" if pred else "")
            else:
                errors.append(
                    f"policies[{i}]: unknown policy {name!r}; choose one of {', '.join(policy_names())}, "
                    f"{LEARNED}@P, {LEARNED}-ind@P or {LEARNED}-vdn@P (an agent trained per point), a trained run folder or sb3:MODEL.zip "
                    "(relative to the spec's folder)"
                )
        if pred is not None and pred not in predictor_names():
            errors.append(f"policies[{i}]: unknown predictor {pred!r}; choose one of {', '.join(predictor_names())}")
        args.append(arg)
    dup = sorted({v for v in value if value.count(v) > 1})
    if dup:
        errors.append(f"policies: {', '.join(dup)} listed more than once; list each policy once")
    return tuple(value), tuple(args)


def _check_vary(value: Any, errors: list[str]) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    if not isinstance(value, dict):
        errors.append(f"vary: expected a table of 'section.key' = [values], got {value!r}")
        return ()
    known = scenario_keys()
    out = []
    for key, vals in value.items():
        path = f'vary."{key}"' if "." in key else f"vary.{key}"
        if isinstance(vals, dict):
            errors.append(f"{path}: a nested table; quote dotted keys: \"{key}.{next(iter(vals), 'key')}\" = [...]")
            continue
        if key in ("sim.slots", "sim.warmup"):
            errors.append(f"{path}: set the spec's top-level {key.split('.')[1]} instead of varying it")
            continue
        if key not in known:
            errors.append(f"{path}: not a scenario key{_suggest(key, known)}; see `desim-uav scenario show paper`")
            continue
        if not isinstance(vals, list) or not vals:
            errors.append(f"{path}: expected a non-empty list of values, got {vals!r}")
            continue
        if not all(_json_safe(v) for v in vals):
            errors.append(f"{path}: values must be finite numbers, strings, booleans or lists of them, "
                          f"got {show_value(vals)}")
            continue
        canon = [_canonical(v) for v in vals]
        if len(set(canon)) != len(canon):
            errors.append(f"{path}: {vals!r} repeats a value; list each once")
            continue
        out.append((key, tuple(vals)))
    return tuple(out)


def _combinations(vary) -> list[tuple[tuple[str, Any], ...]]:
    keys = [k for k, _ in vary]
    return [tuple(zip(keys, combo, strict=True)) for combo in itertools.product(*(v for _, v in vary))]


def _label(combo: tuple[tuple[str, Any], ...]) -> str:
    return "{" + ", ".join(f"{k} = {_canonical(v)}" for k, v in combo) + "}"


def _check_combinations(base, vary, errors: list[str]) -> None:
    """Every combination must give a valid scenario; list the failures (the first few in full)."""
    bad = 0
    for combo in _combinations(vary):
        try:
            base.override(dict(combo))
        except DesimError as exc:
            bad += 1
            if bad <= MAX_COMBO_ERRORS:
                errors.extend(f"vary {_label(combo)}: {line}" for line in exc.lines())
    if bad > MAX_COMBO_ERRORS:
        errors.append(f"vary: {bad - MAX_COMBO_ERRORS} more combinations fail in the same way; fix the values above")


def _check_trained_shapes(base, vary, policies, policy_args, train, errors: list[str]) -> None:
    """A trained run folder acts only on its own shape (devices, UAVs), and the per-device network of a
    drl@P policy needs a fixed layout: name the first vary point that breaks either."""
    folders = []
    for i, (p, arg) in enumerate(zip(policies, policy_args, strict=True)):
        path = Path(arg.partition("@")[0])
        if not is_learned(p) and not p.startswith("sb3:") and (path / "scenario.toml").is_file():  # a run folder
            try:
                trained = load_scenario(str(path / "scenario.toml"))
            except DesimError:
                continue  # the run itself reports an unreadable folder
            folders.append((i, p, trained.devices.count, trained.uav.count))
    device_net = train is not None and train.config(train.seeds[0])["network"]["kind"] == "device"
    for combo in _combinations(vary):
        sc = base.override(dict(combo)) if combo else base
        where = f"vary point {_label(combo)}" if combo else "the scenario"
        for i, p, d, u in folders:
            if (sc.devices.count, sc.uav.count) != (d, u):
                errors.append(f"policies[{i}]: {p!r} was trained with D={d}, U={u}, but {where} has "
                              f"D={sc.devices.count}, U={sc.uav.count}; drop it or use {LEARNED}@P to train an "
                              "agent per point")
                folders = [f for f in folders if f[0] != i]
        if device_net and not sc.sim.fixed_world:
            errors.append(f"train: the per-device network needs sim.fixed_world = true, and {where} has it false; "
                          "set it, or train.network.kind = 'mlp'")
            device_net = False


def expand(spec: SweepSpec) -> list[RunSpec]:
    """The runs of the spec: vary combinations (outermost, in spec order) x policies x (a learned
    policy's training seeds) x seeds. A learned policy's run holds its :class:`AgentSpec`."""
    base = load_scenario(tomllib.loads(spec.scenario_toml))
    runs = []
    for combo in _combinations(spec.vary):
        toml = dump_toml(base.override(dict(combo)), with_docs=False) if combo else spec.scenario_toml
        for policy, arg in zip(spec.policies, spec.policy_args, strict=True):
            agents = ([make_agent(policy, toml, combo, spec.train, s) for s in spec.train.seeds]
                      if is_learned(policy) and spec.train is not None else [None])
            for agent in agents:
                for seed in spec.seeds:
                    rid = run_id(toml, policy, seed, spec.slots, spec.warmup, agent.agent_id if agent else None)
                    runs.append(RunSpec(rid, len(runs), policy, arg, seed, spec.slots, spec.warmup, combo, toml, agent))
    return runs


def agents_of(plan: list[RunSpec]) -> dict[str, AgentSpec]:
    """The plan's agents by id, in plan order (runs of one agent share it)."""
    out: dict[str, AgentSpec] = {}
    for r in plan:
        if r.agent is not None:
            out.setdefault(r.agent.agent_id, r.agent)
    return out
