"""The table of the central-against-decentralised study: a sweep of ``scenarios/sweep_team.toml`` summarised.

    desim-uav sweep scenarios/sweep_team.toml --out out/sweep-team --jobs 2
    python benchmarks/team_study.py out/sweep-team            # or the committed docs/studies/team/results.csv

Per UAV count and policy: ergodic AoI, accumulative regret, power (nW) and mean reward r(t). A baseline's
mean is over the evaluation seeds; a learned family's over its training seeds (the unit: each seed's mean
over the same evaluation seeds), with the 95 % t-interval over them. "− greedy@fa" is the reward
difference from greedy fed the same FA, paired on the evaluation seeds within each training seed; "− drl"
is a decentralised family's difference from the central learner, training seed k against training seed k
(independent agents, the same evaluation seeds), and its share of the central learner's |reward|.
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

from analysis.confidence import t_interval

METRICS = (("ergodic_age", "AoI", 1.0), ("accumulative_regret", "regret", 1.0), ("ergodic_power_w", "power (nW)", 1e9),
           ("mean_reward", "reward", 1.0))
CENTRAL = "drl@fa"


def load(path: Path) -> dict:
    """{U: {policy: {train_seed or None: {eval seed: row}}}} from a sweep folder's results.csv (or that file)."""
    out: dict = defaultdict(lambda: defaultdict(dict))
    with (path / "results.csv" if path.is_dir() else path).open(newline="") as fh:
        for row in csv.DictReader(fh):
            ts = int(row["train_seed"]) if row["train_seed"] else None
            out[int(row["uav.count"])][row["policy"]].setdefault(ts, {})[int(row["seed"])] = row
    return out


def per_unit(runs: dict, key: str) -> list[float]:
    """One value per unit: a training seed's mean over its evaluation seeds, or each evaluation seed's value."""
    if None in runs:
        return [float(r[key]) for _, r in sorted(runs[None].items())]
    return [sum(float(r[key]) for r in seeds.values()) / len(seeds) for _, seeds in sorted(runs.items())]


def fmt(values: list[float], scale: float = 1.0, digits: int = 2) -> str:
    iv = t_interval([v * scale for v in values])
    return f"{iv.mean:.{digits}f} ± {iv.half_width:.{digits}f}"


def diff_greedy(runs: dict, greedy: dict) -> list[float]:
    g = {s: float(r["mean_reward"]) for s, r in greedy[None].items()}
    return [sum(float(r["mean_reward"]) - g[s] for s, r in seeds.items()) / len(seeds) for _, seeds in sorted(runs.items())]


def render(path: Path) -> str:
    """The study's markdown table (the module docstring)."""
    data = load(path)
    head = [label for _, label, _ in METRICS] + ["− greedy@fa [95 % CI]", "− drl [95 % CI] (share)"]
    lines = ["| U | policy | " + " | ".join(head) + " |", "| ---: | --- |" + " ---: |" * len(head)]
    for u in sorted(data):
        pols = data[u]
        central = pols.get(CENTRAL)
        for policy, runs in pols.items():
            cells = [fmt(per_unit(runs, key), scale, 3 if key == "ergodic_power_w" else 2) for key, _, scale in METRICS]
            learned = None not in runs
            if learned and "greedy@fa" in pols:
                iv = t_interval(diff_greedy(runs, pols["greedy@fa"]))
                cells.append(f"{iv.mean:+.2f} [{iv.low:+.2f}, {iv.high:+.2f}]")
            else:
                cells.append("")
            both = sorted(set(runs) & set(central or {})) if learned else []
            if both and policy != CENTRAL:  # training seed k against the central learner's seed k
                mine = per_unit({k: runs[k] for k in both}, "mean_reward")
                ref = per_unit({k: central[k] for k in both}, "mean_reward")
                iv = t_interval([a - b for a, b in zip(mine, ref, strict=True)])
                share = iv.mean / abs(sum(ref) / len(ref))
                cells.append(f"{iv.mean:+.2f} [{iv.low:+.2f}, {iv.high:+.2f}] ({share:+.1%})")
            else:
                cells.append("")
            lines.append(f"| {u} | {policy} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("path", type=Path, help="a sweep folder of scenarios/sweep_team.toml, or its results.csv")
    print(render(ap.parse_args().path), end="")


if __name__ == "__main__":
    main()
