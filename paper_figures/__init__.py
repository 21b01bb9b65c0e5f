"""One script per figure and table of the paper, run through the profiles of :mod:`paper_figures.profiles`.

It sits above ``analysis``, ``policies`` and ``desim_uav``; only the command line imports it.

Each module has ``run(profile, out_dir, progress=None) -> list[Path]`` and runs
alone as ``python -m paper_figures.fig8 --profile quick --out DIR``; the
``desim-uav figures`` command runs them in the order of :data:`FIGURES`, which
trains the shared DQN agents first (Fig. 8) and reuses them after.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from desim_uav.errors import DesimError

#: figure name -> module, in the order the whole set runs
FIGURES = ("fig8", "table3", "table2", "fig4a", "fig4b", "fig9")


def check_names(names) -> list[str]:
    bad = [n for n in names if n not in FIGURES]
    if bad:
        raise DesimError(f"--only: unknown figure {', '.join(map(repr, bad))}; choose from {', '.join(FIGURES)}")
    return [n for n in FIGURES if n in set(names)]


def agent_specs(profile, names) -> list:
    """Every DQN agent the figures ``names`` need (:class:`analysis.sweep.training.AgentSpec`), each once."""
    from paper_figures import agent_cache, fig4b

    specs = []
    if set(names) & {"fig8", "table2", "table3"}:
        sc = agent_cache.scenario_for(profile)
        specs += [agent_cache.spec(profile, sc, p, s) for p in profile.drl_predictors for s in profile.train_seeds]
    if "fig9" in names:
        specs += [agent_cache.spec(profile, agent_cache.scenario_for(profile, z), p, s)
                  for p in profile.fig9_predictors for z in profile.zeta_grid for s in profile.train_seeds]
    if "fig4b" in names:
        specs.append(agent_cache.spec(profile, fig4b.scenario(profile), profile.fig4b_predictor, profile.train_seeds[0]))
    return list({a.agent_id: a for a in specs}.values())


def eval_requests(profile, names, out_dir: Path) -> list:
    """Every evaluation of Figs. 8 and 9 among ``names`` (:class:`paper_figures.eval_cache.Request`), as the
    scripts ask :func:`paper_figures.eval_cache.evaluate` for them."""
    from paper_figures import agent_cache
    from paper_figures.eval_cache import request
    from paper_figures.style import BASELINES

    agents = agent_cache.store(out_dir)
    out = []

    def learned(sc, predictor, slots, reps):
        for s in profile.train_seeds:
            a = agent_cache.spec(profile, sc, predictor, s)
            folder = agents.dir(a.agent_id)
            out.append(request(sc, str(folder), slots, profile.eval_seed, reps, folder.name, a.agent_id))

    base = agent_cache.scenario_for(profile)
    if "fig8" in names:
        out += [request(base, b, profile.eval_slots, profile.eval_seed, profile.replications, b) for b in BASELINES]
        for p in profile.drl_predictors:
            learned(base, p, profile.eval_slots, profile.replications)
    if "fig9" in names:
        for p in profile.fig9_predictors:
            for z in profile.zeta_grid:
                learned(agent_cache.scenario_for(profile, z), p, profile.eval_slots, profile.fig9_replications)
        out += [request(base, b, profile.eval_slots, profile.eval_seed, profile.fig9_replications)
                for b in BASELINES]
    return out


def run_all(profile, out_dir: str | Path, only=None, progress=None, backend=None) -> dict[str, list[Path]]:
    """Run the figure scripts (all, or ``only`` those named) and return the files each wrote.

    Every agent they need is trained first, and every evaluation of Figs. 8 and 9 run, on ``backend``
    (:func:`analysis.sweep.backends.make_backend`; default: in this process), one scheduler for both
    (an agent's evaluations start once it is trained). Each script's wall time, and that work's as
    ``agents``, goes to ``OUT/timings.json`` (:mod:`paper_figures.timings`).
    """
    names = check_names(only) if only else list(FIGURES)
    import time

    from paper_figures import eval_cache, timings
    from paper_figures.runner import OVERALL, report

    started = time.time()
    eval_cache.run_ahead(agent_specs(profile, names), eval_requests(profile, names, Path(out_dir)), Path(out_dir),
                         backend, progress)
    timings.record(Path(out_dir), "agents", started, time.time(), profile.name)
    written: dict[str, list[Path]] = {}
    for i, name in enumerate(names):
        report(progress, OVERALL, i, len(names))
        module = importlib.import_module(f"paper_figures.{name}")
        started = time.time()
        written[name] = module.run(profile, Path(out_dir), progress)
        timings.record(Path(out_dir), name, started, time.time(), profile.name)
    report(progress, OVERALL, len(names), len(names))
    return written
