"""The figures' trained DQN agents: the sweeps' agent store and scheduler, shared by every figure.

Layout of an output folder::

    OUT/fig8a.png, fig8a.pdf, fig8a.csv, fig8_summary.json, table2.csv, table2.md, ...
    OUT/agents/<id>/      one agent (analysis.sweep.agents: a `desim-uav train` run folder + agent.json)
    OUT/evals/<key>.json + <key>.npz                 cached evaluations (eval_cache.py)

An agent is keyed by what determines it (the scenario's TOML, which holds
zeta, the predictor and every DQN setting with its training seed:
:func:`analysis.sweep.training.agent_id`), so every figure that needs it finds
it: Fig. 8, Fig. 4b, Tables II and III and Fig. 9 share them. The profile
trains one agent per setting and training seed (``Profile.train_seeds``).
:func:`train_all` trains every agent of the figures asked for up front,
through the same scheduler as ``desim-uav sweep`` (``--jobs N``, ``--backend
ray``); :func:`agents` trains in this process whatever is still missing, so a
script also runs alone. A killed training goes on from its last checkpoint.
"""

from __future__ import annotations

import csv
import hashlib
import math
from pathlib import Path

from analysis.sweep.agents import AgentStore
from analysis.sweep.training import FAMILIES, AgentSpec, TrainSettings, make_agent
from desim_uav.scenario import dump_toml, load_scenario
from paper_figures.profiles import Profile
from paper_figures.runner import Progress, report

#: the progress label of the agents' training (steps over all agents)
TRAIN_LABEL = "train agents (steps)"


def scenario_for(profile: Profile, zeta: tuple[float, float] | None = None):
    """The profile's scenario with reward weights ``zeta`` (default: the profile's)."""
    z1, z2 = profile.zeta if zeta is None else zeta
    return load_scenario(profile.scenario).override({
        "reward.zeta1": float(z1), "reward.zeta2": float(z2),
        "observation.lstm_train_slots": profile.lstm_train_slots,  # what LSTM-DRL's online predictor trains on
    })


def digest(scenario) -> str:
    return hashlib.sha256(dump_toml(load_scenario(scenario), with_docs=False).encode()).hexdigest()[:10]


def train_settings(profile: Profile, n_uavs: int) -> TrainSettings:
    """The profile's DQN settings as a sweep's ``[train]`` table."""
    from policies.dqn.config import DqnConfig

    settings = {"horizon": profile.horizon, "update.learning_starts": profile.learning_starts}
    if DqnConfig.from_recipe(profile.recipe).eval is not None:  # the recipe selects held-out best weights
        settings["eval.slots"] = profile.selection_slots
    return TrainSettings(profile.recipe, profile.train_steps(n_uavs), tuple(profile.train_seeds), settings)


def spec(profile: Profile, scenario, predictor: str, seed: int) -> AgentSpec:
    """The agent trained on ``scenario`` with ``predictor`` and training seed ``seed``."""
    sc = load_scenario(scenario)
    family = next(f for f, learner in FAMILIES.items() if learner == profile.learner)
    return make_agent(f"{family}@{predictor}", dump_toml(sc, with_docs=False), (), train_settings(profile, sc.uav.count),
                      seed)


def store(out_dir: Path) -> AgentStore:
    return AgentStore(Path(out_dir) / "agents")


def train_all(specs: list[AgentSpec], out_dir: Path, backend=None, progress: Progress | None = None,
              runs: list | None = None, run_label: str = "", run_task=None, done=None, failed=None) -> None:
    """Train every agent of ``specs`` that is not trained yet, on ``backend`` (default: in this process).

    ``runs`` go through the same scheduler with ``run_task``, ``done`` and ``failed``
    (:meth:`analysis.sweep.scheduler.Scheduler.run`), each as soon as its agent is trained; their progress
    is reported as ``run_label``.
    """
    from analysis.sweep.backends import InProcess
    from analysis.sweep.scheduler import TRAIN, Scheduler
    from analysis.sweep.store import versions

    agents = store(out_dir)
    todo = [a for a in {s.agent_id: s for s in specs}.values() if not agents.is_trained(a.agent_id)]
    runs = runs or []
    backend = backend or InProcess()
    if not todo and not runs:
        backend.close()
        return

    def tell(kind: str, done: int, total: int) -> None:
        report(progress, TRAIN_LABEL if kind == TRAIN else run_label, done, total)

    Scheduler(agents, backend, versions()).run(todo, runs, run_task=run_task, done=done, failed=failed,
                                               progress=tell if progress else None)
    check_trained(agents, todo)


def check_trained(agents: AgentStore, specs: list[AgentSpec]) -> None:
    """One line naming the first agent of ``specs`` that did not finish training, and how many did not."""
    from desim_uav.errors import DesimError

    bad = [a for a in specs if not agents.is_trained(a.agent_id)]
    if bad:
        err = agents.error(bad[0].agent_id) or {}
        raise DesimError(f"{len(bad)} agents failed to train, e.g. {bad[0].policy} seed {bad[0].train_seed}: "
                         f"{err.get('message', 'unknown error')} (traceback in {agents.error_path(bad[0].agent_id)})")


def agents(profile: Profile, scenario, predictor: str, out_dir: Path, progress: Progress | None = None,
           seeds: tuple[int, ...] | None = None) -> list[Path]:
    """The folders of the agents trained on ``scenario`` with ``predictor``, one per training seed (``seeds``,
    default the profile's; trained here if missing)."""
    specs = [spec(profile, scenario, predictor, s) for s in (profile.train_seeds if seeds is None else seeds)]
    train_all(specs, out_dir, progress=progress)
    return [store(out_dir).dir(a.agent_id) for a in specs]


def log_rows(run_dir: Path) -> list[dict[str, float]]:
    """The per-episode rows of a run's ``log.csv`` (step, episode, episode_reward, mean_aoi, ...)."""
    with (Path(run_dir) / "log.csv").open() as fh:
        return [{k: float(v) if v not in ("", "nan") else math.nan for k, v in row.items()} for row in csv.DictReader(fh)]
