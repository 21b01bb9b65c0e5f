"""Fig. 9a-b: ergodic age and ergodic power across the (zeta_1, zeta_2) settings, for FA-DRL and LSTM-DRL.

One agent per setting and predictor is trained with those weights in eq.
(reward_function) (cached; the profile's own zeta is Fig. 8's agent) and
evaluated on ``fig9_replications`` runs of ``eval_slots`` slots (common
random numbers). A_e = (1/T) sum_t A-bar(t) and P_e = (1/T) sum_t P-bar(t)
(Sec. VI-B) do not depend on zeta, so every point is comparable; RW is drawn
as a reference line. Settings are ordered by zeta_1, then zeta_2, as the
paper sweeps zeta_1 on its x-axis.

Writes fig9a.{png,pdf}, fig9b.{png,pdf}, fig9.csv (A_e, P_e and R_c with 95%
CIs per setting and predictor) and fig9_summary.json.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from paper_figures import common
from paper_figures.common import COLORS, LABELS, Progress
from paper_figures.plotting import figure, finish
from paper_figures.profiles import Profile

PANELS = (("fig9a", "ergodic_age", "Fig. 9a: ergodic age", "ergodic age $A_e$ (slots)", 1.0),
          ("fig9b", "ergodic_power_w", "Fig. 9b: ergodic power", "ergodic power $P_e$ (nW)", 1e9))
METRICS = ("ergodic_age", "ergodic_power_w", "accumulative_regret")


def settings(profile: Profile) -> list[tuple[float, float]]:
    return sorted({(float(a), float(b)) for a, b in profile.zeta_grid})


def run(profile: Profile, out_dir: Path, progress: Progress | None = None) -> list[Path]:
    """Fig. 9a-b: ergodic age and power across (zeta_1, zeta_2), FA-DRL and LSTM-DRL."""
    out_dir = Path(out_dir)
    grid = settings(profile)
    n, seed, reps = profile.eval_slots, profile.eval_seed, profile.fig9_replications
    results: dict[str, list[dict]] = {}
    predictors = profile.fig9_predictors
    for pred in predictors:
        results[pred] = []
        for z in grid:
            sc = common.scenario_for(profile, z)
            run_dir = common.agent(profile, sc, pred, out_dir, progress, label="fig9: ")
            results[pred].append(common.evaluate(out_dir, sc, str(run_dir), n, seed, reps, progress,
                                                 label="fig9: ", key=run_dir.name))
    rw = common.evaluate(out_dir, common.scenario_for(profile), "random", n, seed, reps, progress, label="fig9: ")
    x = np.arange(len(grid))
    ticks = [f"({a:g}, {b:g})" for a, b in grid]
    cap = common.caption(profile, reps, n, f"{profile.scenario}; RW: dashed line")
    written: list[Path] = []
    for name, key, title, ylabel, scale in PANELS:
        fig, (ax,) = figure()
        for i, pred in enumerate(predictors):
            label = LABELS[pred]
            mean = np.array([r[key] for r in results[pred]]) * scale
            half = np.array([r["ci95"][key]["half_width"] for r in results[pred]]) * scale
            ax.errorbar(x + (i - 0.5) * 0.12, mean, yerr=half, fmt="o-", capsize=4, color=COLORS[label], label=label)
        rw_mean, rw_half = rw[key] * scale, rw["ci95"][key]["half_width"] * scale
        ax.axhline(rw_mean, color=COLORS["RW"], ls="--", label="RW")
        ax.axhspan(rw_mean - rw_half, rw_mean + rw_half, color=COLORS["RW"], alpha=0.15, lw=0)
        ax.set_xticks(x, ticks)
        ax.set_xlabel("reward weights $(\\zeta_1, \\zeta_2)$")
        ax.set_ylabel(ylabel)
        written += finish(fig, [ax], out_dir / name, title, cap)
    header = ["zeta1", "zeta2", "predictor"] + [c for m in METRICS for c in (m, f"{m} ci95")]
    rows = []
    summary: dict = {"profile": profile.name, "slots": n, "replications": reps, "settings": grid, "points": {}}
    for pred in predictors:
        for z, r in zip(grid, results[pred], strict=True):
            rows.append([z[0], z[1], LABELS[pred], *[v for m in METRICS for v in (r[m], r["ci95"][m]["half_width"])]])
            summary["points"][f"{LABELS[pred]} ({z[0]:g}, {z[1]:g})"] = {m: {"mean": r[m], "ci95": r["ci95"][m]} for m in METRICS}
    rows.append(["", "", "RW", *[v for m in METRICS for v in (rw[m], rw["ci95"][m]["half_width"])]])
    summary["rw"] = {m: {"mean": rw[m], "ci95": rw["ci95"][m]} for m in METRICS}
    summary["best_aoi_setting"] = {LABELS[p]: grid[int(np.argmin([r["ergodic_age"] for r in results[p]]))] for p in predictors}
    summary["lowest_power_setting"] = {LABELS[p]: grid[int(np.argmin([r["ergodic_power_w"] for r in results[p]]))]
                                       for p in predictors}
    summary["lowest_regret_setting"] = {LABELS[p]: grid[int(np.argmin([r["accumulative_regret"] for r in results[p]]))]
                                        for p in predictors}
    written.append(common.write_rows(out_dir / "fig9.csv", header, rows))
    written.append(common.write_json(out_dir / "fig9_summary.json", summary))
    return written


if __name__ == "__main__":
    raise SystemExit(common.script_main("fig9", run))
