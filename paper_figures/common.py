"""What every figure script shares: scenarios, the cache of trained agents and evaluations, atomic writers.

Layout of an output folder::

    OUT/fig8a.png, fig8a.pdf, fig8a.csv, fig8_summary.json, table2.csv, table2.md, ...
    OUT/agents/<predictor>_z<z1>-<z2>_n<steps>_s<seed>_<scenario digest>_<DQN settings digest>/   DQN run folders
    OUT/evals/<key>.json + <key>.npz                                         cached evaluations

An agent folder is keyed by everything that determines it (predictor, the
scenario's TOML, which holds zeta, the number of steps and the seed), so every
figure that needs that agent finds it: Fig. 8, Fig. 4b, Tables II and III and
Fig. 9 share them. :func:`policies.dqn.train.train` returns at once for a
finished run and resumes an interrupted one from its last checkpoint.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import math
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from desim_uav.atomic import atomic_write_text
from desim_uav.errors import DesimError
from desim_uav.recorder import atomic_savez
from desim_uav.scenario import dump_toml, load_scenario
from paper_figures.profiles import PROFILES, Profile, get_profile

#: ``progress(label, done, total)``: what long work reports, e.g. ("fig8: train fa", 2048, 30000)
Progress = Callable[[str, int, int], None]

#: the label of the whole set's bar (``desim-uav figures``)
OVERALL = "figures"

#: the baselines of Figs. 8 and 9, RW first (the paired reference)
BASELINES = ("random", "tdma", "greedy@fa", "genie")

#: display names: the paper's where it has one
LABELS = {
    "random": "RW",
    "tdma": "TDMA",
    "greedy@fa": "greedy-AoI (FA)",
    "genie": "greedy-genie",
    "fa": "FA-DRL",
    "lstm": "LSTM-DRL",
    "bayes": "Bayes-DRL",
    "genie-drl": "genie-DRL",
}
COLORS = {
    "RW": "tab:gray", "TDMA": "tab:brown", "greedy-AoI (FA)": "tab:olive", "greedy-genie": "tab:pink",
    "FA-DRL": "tab:blue", "LSTM-DRL": "tab:red", "Bayes-DRL": "tab:purple", "genie-DRL": "tab:green",
}


def report(progress: Progress | None, label: str, done: int, total: int) -> None:
    if progress is not None:
        progress(label, done, total)


# -- scenarios ---------------------------------------------------------------------------

def scenario_for(profile: Profile, zeta: tuple[float, float] | None = None):
    """The profile's scenario with reward weights ``zeta`` (default: the profile's)."""
    z1, z2 = profile.zeta if zeta is None else zeta
    return load_scenario(profile.scenario).override({
        "reward.zeta1": float(z1), "reward.zeta2": float(z2),
        "observation.lstm_train_slots": profile.lstm_train_slots,  # what LSTM-DRL's online predictor trains on
    })


def digest(scenario) -> str:
    return hashlib.sha256(dump_toml(load_scenario(scenario), with_docs=False).encode()).hexdigest()[:10]


# -- trained agents ------------------------------------------------------------------------

def dqn_config(profile: Profile, n_uavs: int):
    from policies.dqn.config import DqnConfig

    settings = dict(total_timesteps=profile.train_steps(n_uavs), horizon=profile.horizon, seed=profile.seed,
                    learning_starts=profile.learning_starts)
    if DqnConfig.from_recipe(profile.recipe, **settings).eval_every:  # the recipe selects held-out best weights
        settings["eval_slots"] = profile.selection_slots
    return DqnConfig.from_recipe(profile.recipe, **settings)


def agent(profile: Profile, scenario, predictor: str, out_dir: Path, progress: Progress | None = None,
          label: str = "") -> Path:
    """The run folder of a DQN trained on ``scenario`` with ``predictor``; trained only if not there yet."""
    from policies.dqn.train import train

    sc = load_scenario(scenario)
    cfg = dqn_config(profile, sc.uav.count)
    z1, z2 = sc.reward.zeta1, sc.reward.zeta2
    run = (Path(out_dir) / "agents"
           / f"{predictor}_z{z1:g}-{z2:g}_n{cfg.total_timesteps}_s{cfg.seed}_{digest(sc)}_{cfg.digest()[:8]}")
    what = f"{label}train {predictor}-DRL z=({z1:g}, {z2:g})"
    with _locked(run.with_name(run.name + ".lock")):  # a second process on the same OUT waits, then reuses it
        train(sc, predictor, cfg, run, progress=(lambda s, n: report(progress, what, s, n)) if progress else None)
    return run


@contextmanager
def _locked(path: Path) -> Iterator[None]:
    """An exclusive advisory lock (``fcntl.flock``) on ``path`` while the block runs."""
    import fcntl

    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def log_rows(run_dir: Path) -> list[dict[str, float]]:
    """The per-episode rows of a run's ``log.csv`` (step, episode, episode_reward, mean_aoi, ...)."""
    with (Path(run_dir) / "log.csv").open() as fh:
        return [{k: float(v) if v not in ("", "nan") else math.nan for k, v in row.items()} for row in csv.DictReader(fh)]


# -- cached evaluations ------------------------------------------------------------------------

def evaluate(out_dir: Path, scenario, policy: str, slots: int, seed: int, replications: int,
             progress: Progress | None = None, label: str = "", key: str | None = None) -> dict[str, Any]:
    """:func:`analysis.figure_data.replicate`, cached under ``OUT/evals``: a rerun reads it back.

    ``key`` names what the policy is (a registry spec, or an agent folder's
    name); with the scenario's digest, slots, seed and replications it keys the cache.
    """
    from analysis.figure_data import replicate

    sc = load_scenario(scenario)
    name = key or Path(policy).name
    stem = f"{name}_{digest(sc)}_n{slots}_s{seed}_r{replications}".replace("@", "-at-")
    base = Path(out_dir) / "evals" / stem
    js, npz = base.with_suffix(".json"), base.with_suffix(".npz")
    if js.exists() and npz.exists():
        res = json.loads(js.read_text())
        with np.load(npz) as data:
            res["_curves"] = {k: data[k] for k in data.files}
        return res
    what = f"{label}evaluate {name}"
    res = replicate(sc, policy, slots, seed, replications,
                    progress=(lambda r, n: report(progress, what, r, n)) if progress else None)
    atomic_savez(npz, res["_curves"])
    write_json(js, {k: v for k, v in res.items() if k != "_curves"})
    return res


# -- atomic writers ------------------------------------------------------------------------------

def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: Path, obj: Any) -> Path:
    return atomic_write_text(path, json.dumps(_plain(obj), indent=2, sort_keys=True) + "\n")


def write_csv(path: Path, columns: dict[str, Any]) -> Path:
    """Columns of equal length as a CSV with a header row."""
    cols = [np.asarray(v).tolist() for v in columns.values()]
    return write_rows(path, list(columns), [list(row) for row in zip(*cols, strict=True)])


def write_rows(path: Path, header: list[str], rows: list[list[Any]]) -> Path:
    """A CSV with a header row; floats with 8 significant digits."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow([f"{v:.8g}" if isinstance(v, (float, np.floating)) else v for v in row])
    return atomic_write_text(path, buf.getvalue())


def write_markdown(path: Path, header: list[str], rows: list[list[Any]], note: str = "") -> Path:
    """A Markdown table; a '|' inside a cell is escaped, so P(w | S) stays one cell."""
    def cell(c: Any) -> str:
        return str(c).replace("|", "\\|")

    lines = ["| " + " | ".join(map(cell, header)) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(map(cell, row)) + " |" for row in rows]
    text = "\n".join(lines) + "\n"
    if note:
        text += "\n" + note.strip() + "\n"
    return atomic_write_text(path, text)


def caption(profile: Profile, replications: int | None = None, slots: int | None = None, extra: str = "",
            dqn: bool = True) -> str:
    """The line under each figure: profile, seeds, replications, training budget."""
    parts = [f"profile {profile.name}"]
    if replications:
        parts.append(f"{replications} replications x {slots} slots, seeds {profile.eval_seed}..{profile.eval_seed + replications - 1}, "
                     "shaded / error bars: 95% t-intervals")
    if dqn:
        parts.append(f"DQN {profile.train_episodes} episodes x {profile.horizon} slots, seed {profile.seed}")
    if extra:
        parts.append(extra)
    return "; ".join(parts)


def fmt(x: float, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:.{digits}g}"


# -- progress bars and the scripts' command line ------------------------------------------------

@contextmanager
def progress_bars(enabled: bool = True) -> Iterator[Progress | None]:
    """A :data:`Progress` drawing one rich bar per label on stderr; None when disabled or not a terminal."""
    if not enabled or not sys.stderr.isatty():
        yield None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.progress import Progress as Bars

    with Bars(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
              TimeRemainingColumn(), console=Console(stderr=True)) as bars:
        tasks: dict[str, Any] = {}

        def update(label: str, done: int, total: int) -> None:
            if label not in tasks:
                tasks[label] = bars.add_task(label, total=total)
            # finished work leaves the display, so it shows the overall bar and what runs now
            bars.update(tasks[label], completed=done, total=total, visible=done < total or label == OVERALL)

        yield update


def script_main(name: str, run: Callable[..., list[Path]], argv: list[str] | None = None) -> int:
    """``python -m paper_figures.NAME --profile P --out DIR``: run one script, print the files written."""
    ap = argparse.ArgumentParser(prog=f"python -m paper_figures.{name}", description=(run.__doc__ or "").strip())
    ap.add_argument("--profile", choices=sorted(PROFILES), default="quick", help="smoke, quick or paper (default quick)")
    ap.add_argument("--out", required=True, help="output folder (agents are cached in OUT/agents)")
    ap.add_argument("--no-progress", action="store_true", help="never draw progress bars")
    args = ap.parse_args(argv)
    try:
        with progress_bars(not args.no_progress) as cb:
            files = run(get_profile(args.profile), Path(args.out), progress=cb)
    except DesimError as exc:
        for line in exc.lines():
            print(f"{name}: error: {line}", file=sys.stderr)
        return 2
    for f in files:
        print(f)
    return 0
