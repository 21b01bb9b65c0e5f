"""Fig. 9a-b: ergodic age and ergodic power across the (zeta_1, zeta_2) settings, for FA-DRL and LSTM-DRL.

One agent per setting, predictor and training seed is trained with those
weights in eq. (reward_function) (cached; the profile's own zeta is Fig. 8's
agents) and evaluated on ``fig9_replications`` runs of ``eval_slots`` slots
(common random numbers); a point's interval is over the training seeds
(:func:`analysis.confidence.nested`). A_e = (1/T) sum_t A-bar(t) and P_e = (1/T) sum_t P-bar(t)
(Sec. VI-B) do not depend on zeta, so every point is comparable; RW is drawn
as a reference line. Settings are ordered by zeta_1, then zeta_2, as the
paper sweeps zeta_1 on its x-axis.

Fig. 9c draws the trade-off the weights buy: every agent and the baselines
(RW, TDMA, greedy-AoI (FA), greedy-genie) as points of ergodic age against
ergodic power and against accumulative regret; filled markers are Pareto
efficient in the three metrics together (no other point is at least as good in
all three and better in one), hollow ones are dominated.

Writes fig9a/b/c.{png,pdf}, fig9.csv (A_e, P_e and R_c with 95% CIs per
setting and predictor, and the baselines, with a ``pareto`` column) and
fig9_summary.json (the same with each point's per-seed values and training
seeds, for :mod:`paper_figures.claims`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from analysis.confidence import nested
from analysis.pareto import pareto_efficient
from paper_figures import agent_cache, eval_cache, runner, style, writers
from paper_figures.plotting import figure, finish
from paper_figures.profiles import Profile
from paper_figures.runner import Progress
from paper_figures.style import BASELINES, COLORS, LABELS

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
            sc = agent_cache.scenario_for(profile, z)
            folders = agent_cache.agents(profile, sc, pred, out_dir, progress)
            results[pred].append(nested([eval_cache.evaluate(out_dir, sc, str(r), n, seed, reps, progress,
                                                             label="fig9: ", key=r.name) for r in folders],
                                        profile.train_seeds))
    base_sc = agent_cache.scenario_for(profile)
    baselines = {LABELS[b]: eval_cache.evaluate(out_dir, base_sc, b, n, seed, reps, progress, label="fig9: ")
                 for b in BASELINES}
    rw = baselines["RW"]
    x = np.arange(len(grid))
    ticks = [f"({a:g}, {b:g})" for a, b in grid]
    cap = style.caption(profile, reps, n, f"{profile.scenario}; RW: dashed line")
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
    points = [(LABELS[p], z, r) for p in predictors for z, r in zip(grid, results[p], strict=True)]
    points += [(label, None, r) for label, r in baselines.items()]
    efficient = pareto_efficient([[r[m] for m in METRICS] for _, _, r in points])
    written += _tradeoff(points, efficient, out_dir, cap.replace("RW: dashed line", "filled: Pareto efficient"))
    header = ["zeta1", "zeta2", "predictor"] + [c for m in METRICS for c in (m, f"{m} ci95")] + ["pareto"]
    rows = []
    summary: dict = {"profile": profile.name, "slots": n, "replications": reps, "settings": grid, "points": {}}
    for (label, z, r), eff in zip(points, efficient, strict=True):
        rows.append([*(z if z else ("", "")), label, *[v for m in METRICS for v in (r[m], r["ci95"][m]["half_width"])],
                     bool(eff)])
        if z:
            summary["points"][f"{label} ({z[0]:g}, {z[1]:g})"] = {**_entry(r), "training_seeds": list(profile.train_seeds)}
    summary["baselines"] = {label: {**_entry(r), "training_seeds": []} for label, r in baselines.items()}
    summary["pareto_efficient"] = [label if z is None else f"{label} ({z[0]:g}, {z[1]:g})"
                                   for (label, z, _), eff in zip(points, efficient, strict=True) if eff]
    summary["rw"] = {m: {"mean": rw[m], "ci95": rw["ci95"][m]} for m in METRICS}
    summary["best_aoi_setting"] = {LABELS[p]: grid[int(np.argmin([r["ergodic_age"] for r in results[p]]))] for p in predictors}
    summary["lowest_power_setting"] = {LABELS[p]: grid[int(np.argmin([r["ergodic_power_w"] for r in results[p]]))]
                                       for p in predictors}
    summary["lowest_regret_setting"] = {LABELS[p]: grid[int(np.argmin([r["accumulative_regret"] for r in results[p]]))]
                                        for p in predictors}
    written.append(writers.write_rows(out_dir / "fig9.csv", header, rows))
    written.append(writers.write_json(out_dir / "fig9_summary.json", summary))
    return written


def _entry(r: dict) -> dict:
    """A point's metrics: mean and 95 % interval, and the per-seed values (common random numbers across points)."""
    out = {**{m: {"mean": r[m], "ci95": r["ci95"][m]} for m in METRICS}, "seeds": [x["seed"] for x in r["replications"]],
           "per_seed": {m: [x[m] for x in r["replications"]] for m in METRICS}}
    if r.get("per_training_seed"):  # several training seeds: the unit of the interval (analysis.confidence.nested)
        out["per_training_seed"] = {m: r["per_training_seed"][m] for m in METRICS}
    return out


def _tradeoff(points, efficient, out_dir: Path, cap: str) -> list[Path]:
    """Fig. 9c: ergodic age against ergodic power (left) and accumulative regret (right)."""
    fig, axes = figure(width=11.0, height=4.6, ncols=2)
    for ax, key, xlabel, scale in ((axes[0], "ergodic_power_w", "ergodic power $P_e$ (nW)", 1e9),
                                   (axes[1], "accumulative_regret", "accumulative regret $R_c$ (resources)", 1.0)):
        seen = set()
        for (label, z, r), eff in zip(points, efficient, strict=True):
            color = COLORS.get(label, "black")
            marker = "o" if z else "s"
            x, y = r[key] * scale, r["ergodic_age"]
            ax.scatter([x], [y], s=46, marker=marker, edgecolors=color, linewidths=1.6,
                       facecolors=color if eff else "none", label=None if label in seen else label, zorder=3)
            seen.add(label)
            ax.annotate(f"({z[0]:g}, {z[1]:g})" if z else label, (x, y), textcoords="offset points", xytext=(4, 4),
                        fontsize=6.5, color=color)
        if key == "accumulative_regret":
            ax.set_xscale("symlog", linthresh=10.0)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("ergodic age $A_e$ (slots)")
    axes[1].grid(alpha=0.3)  # finish() grids and legends the first panel; one legend serves both
    return finish(fig, axes[:1], out_dir / "fig9c", "Fig. 9c: what the reward weights trade, with the baselines",
                  cap, legend_below=True)


if __name__ == "__main__":
    raise SystemExit(runner.script_main("fig9", run))
