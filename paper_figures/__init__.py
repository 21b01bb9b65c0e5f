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


def run_all(profile, out_dir: str | Path, only=None, progress=None) -> dict[str, list[Path]]:
    """Run the figure scripts (all, or ``only`` those named) and return the files each wrote.

    Each script's wall time goes to ``OUT/timings.json`` (:mod:`paper_figures.timings`).
    """
    names = check_names(only) if only else list(FIGURES)
    import time

    from paper_figures import timings
    from paper_figures.runner import OVERALL, report

    written: dict[str, list[Path]] = {}
    for i, name in enumerate(names):
        report(progress, OVERALL, i, len(names))
        module = importlib.import_module(f"paper_figures.{name}")
        started = time.time()
        written[name] = module.run(profile, Path(out_dir), progress)
        timings.record(Path(out_dir), name, started, time.time(), profile.name)
    report(progress, OVERALL, len(names), len(names))
    return written
