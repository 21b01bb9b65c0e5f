"""Fig. 8a-c: average age, accumulative regret and accumulative power over time (D = 10, U = 2, zeta = (25, 500)).

Curves: RW, FA-DRL, LSTM-DRL and genie-DRL (the paper's "genie-aided scheme":
the DRL with perfect knowledge of the active devices), plus TDMA,
greedy-AoI fed by the FA, greedy-genie (greedy-AoI that sees W(t)) and
Bayes-DRL (the DRL fed by the exact Bayesian filter). Each curve is the mean
over replications on common random numbers (seeds eval_seed..), with a 95%
t-band; a DRL curve pools its agents of every training seed
(``Profile.train_seeds``), and its ergodic metrics carry the 95 % interval
over training seeds, the evaluation seeds nested in each
(:func:`analysis.confidence.nested`).

* 8a: the running average age (1/t) sum_{s<=t} A-bar(s), A-bar(t) = (1/D) sum_d A_d(t) (Sec. VI-B);
* 8b: accumulative regret R_c(t) = sum_{s<=t} R(s);
* 8c: accumulative power sum_{s<=t} P-bar(s), P-bar(t) = (1/D) sum_d P_d(t), in nW.

Writes fig8a/b/c.{png,pdf,csv}, fig8_ergodic.csv (ergodic metrics with CIs
and the paired difference from RW) and fig8_summary.json (the same, with each
metric's per-seed values, each agent's training seeds and its means per
training seed, from which :mod:`paper_figures.claims` judges the paper's
orderings).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from analysis.confidence import nested, paired_differences
from analysis.figure_data import running_mean
from paper_figures import agent_cache, eval_cache, runner, style, writers
from paper_figures.plotting import band, figure, finish
from paper_figures.profiles import Profile
from paper_figures.runner import Progress
from paper_figures.style import BASELINES, COLORS, LABELS

METRICS = ("ergodic_age", "ergodic_power_w", "accumulative_regret", "mean_reward", "delivery_ratio")
PANELS = (
    ("fig8a", "avg_age", "Fig. 8a: average age", "average age $\\frac{1}{t}\\sum_{s\\leq t}\\bar A(s)$ (slots)", 1.0),
    ("fig8b", "cum_regret", "Fig. 8b: accumulative regret", "accumulative regret $R_c(t)$ (resources)", 1.0),
    ("fig8c", "cum_power_w", "Fig. 8c: accumulative power", "accumulative power $\\sum_{s\\leq t}\\bar P(s)$ (nW)", 1e9),
)


def drl_label(predictor: str) -> str:
    return LABELS["genie-drl"] if predictor == "genie" else LABELS[predictor]


def agents(profile: Profile, out_dir: Path, progress: Progress | None = None) -> dict[str, list[Path]]:
    """The DRL agents of Fig. 8 at the profile's zeta, by predictor, one per training seed (trained once)."""
    sc = agent_cache.scenario_for(profile)
    return {p: agent_cache.agents(profile, sc, p, out_dir, progress) for p in profile.drl_predictors}


def evaluations(profile: Profile, out_dir: Path, progress: Progress | None = None) -> list[dict]:
    """RW first (the paired baseline), then the other baselines and the DRL agents."""
    sc = agent_cache.scenario_for(profile)
    runs = agents(profile, out_dir, progress)

    def evaluate(spec: str, key: str) -> dict:
        return eval_cache.evaluate(out_dir, sc, spec, profile.eval_slots, profile.eval_seed, profile.replications,
                                   progress, label="fig8: ", key=key)

    results = [{**evaluate(b, b), "policy": LABELS[b]} for b in BASELINES]
    for p, folders in runs.items():
        res = nested([evaluate(str(r), r.name) for r in folders], profile.train_seeds)
        results.append({**res, "policy": drl_label(p)})
    paired_differences(results, METRICS)
    return results


def run(profile: Profile, out_dir: Path, progress: Progress | None = None) -> list[Path]:
    """Fig. 8a-c: average age, accumulative regret, accumulative power over time."""
    out_dir = Path(out_dir)
    results = evaluations(profile, out_dir, progress)
    t = np.arange(1, profile.eval_slots + 1)
    cap = style.caption(profile, profile.replications, profile.eval_slots,
                         f"{profile.scenario}, zeta = ({profile.zeta[0]:g}, {profile.zeta[1]:g})")
    written: list[Path] = []
    for name, key, title, ylabel, scale in PANELS:
        fig, (ax,) = figure()
        cols: dict[str, np.ndarray] = {"slot": t}
        for res in results:
            rows = res["_curves"][key]
            rows = running_mean(rows) if key == "avg_age" else rows
            mean, half = band(ax, t, rows, res["policy"], COLORS.get(res["policy"]), scale=scale,
                              ls="-" if "DRL" in res["policy"] or res["policy"] == "RW" else "--")
            cols[res["policy"]] = mean
            cols[f"{res['policy']} lo"] = mean - half
            cols[f"{res['policy']} hi"] = mean + half
        ax.set_xlabel("time slot t")
        ax.set_ylabel(ylabel)
        written += finish(fig, [ax], out_dir / name, title, cap, legend_below=True)
        written.append(writers.write_csv(out_dir / f"{name}.csv", cols))
    written += _tables(profile, out_dir, results)
    return written


def _tables(profile: Profile, out_dir: Path, results: list[dict]) -> list[Path]:
    header = ["policy"]
    for m in METRICS:
        header += [m, f"{m} ci95", f"{m} minus RW", f"{m} minus RW lo", f"{m} minus RW hi"]
    rows, summary = [], {}
    learned = {drl_label(p) for p in profile.drl_predictors}
    for res in results:
        row = [res["policy"]]
        entry = {}
        for m in METRICS:
            ci = res["ci95"][m]
            d = res.get("paired", {}).get(m, {})
            row += [res[m], ci["half_width"], d.get("mean", 0.0), d.get("low", 0.0), d.get("high", 0.0)]
            entry[m] = {"mean": res[m], "ci95": ci, "minus_rw": d or None}
        entry["seeds"] = [r["seed"] for r in res["replications"]]
        entry["per_seed"] = {m: [r[m] for r in res["replications"]] for m in METRICS}
        entry["training_seeds"] = list(profile.train_seeds) if res["policy"] in learned else []
        if res.get("per_training_seed"):
            entry["per_training_seed"] = {m: res["per_training_seed"][m] for m in METRICS}
        entry["predictor"] = res["predictor"]
        rows.append(row)
        summary[res["policy"]] = entry
    out = [writers.write_rows(out_dir / "fig8_ergodic.csv", header, rows)]
    out.append(writers.write_json(out_dir / "fig8_summary.json", {
        "profile": profile.name, "learner": profile.learner, "scenario": profile.scenario, "zeta": profile.zeta, "slots": profile.eval_slots,
        "replications": profile.replications, "train_episodes": profile.train_episodes, "horizon": profile.horizon,
        "recipe": profile.recipe, "train_seeds": list(profile.train_seeds), "policies": summary,
    }))
    return out


if __name__ == "__main__":
    raise SystemExit(runner.script_main("fig8", run))
