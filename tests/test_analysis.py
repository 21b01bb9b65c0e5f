"""analysis: metrics from a hand-made record, t-intervals and paired differences by hand."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from analysis.confidence import aggregate, paired_differences, t_interval
from desim_uav.metrics import series, summarize
from desim_uav.recorder import RunRecord


def hand_record():
    rec = RunRecord.allocate(4, d=2, u=1, k=1, full=False)
    a = rec.arrays
    a["aoi_sum"][:] = [2, 4, 3, 5]  # mean age 1, 2, 1.5, 2.5
    a["power_sum_w"][:] = [2e-9, 0, 4e-9, 0]  # mean power 1 nW, 0, 2 nW, 0
    a["regret"][:] = [0, 1, 0, 2]
    a["deliveries"][:] = [1, 0, 1, 0]
    a["active_count"][:] = [1, 2, 1, 2]
    a["mode"][:, 0] = [0, 1, 2, 0]
    a["cost"][:, 0] = [3, 3, 0, 5]
    rec.meta.update(reward=(25.0, 500.0, "nW"), regret_per_device=False, power_ref_w=3.1e-11, battery_j=10000.0,
                    battery_quanta=200, warmup=0)
    return rec


def test_summary_by_hand():
    s = summarize(hand_record())
    assert s["ergodic_age"] == pytest.approx(1.75)
    assert s["ergodic_power_w"] == pytest.approx(0.75e-9)
    assert s["accumulative_regret"] == 3
    assert s["deliveries"] == 2 and s["delivery_ratio"] == pytest.approx(2 / 6)
    assert s["recharge_trips"] == 1
    assert s["energy_j"] == pytest.approx(11 * 50.0)
    # r(t) = -(A + 25 P_nW) - 500 R: -(1 + 25), -(2) - 500, -(1.5 + 50), -(2.5) - 1000
    r = series(hand_record())["reward"]
    np.testing.assert_allclose(r, [-26, -502, -51.5, -1002.5])
    assert s["mean_reward"] == pytest.approx(np.mean([-26, -502, -51.5, -1002.5]))
    # R(t) per device (D = 2): 250 per unit of regret
    rec = hand_record()
    rec.meta["regret_per_device"] = True
    np.testing.assert_allclose(series(rec)["reward"], [-26, -252, -51.5, -502.5])


def test_warmup_cut():
    s = summarize(hand_record(), warmup=2)
    assert s["ergodic_age"] == pytest.approx(2.0) and s["accumulative_regret"] == 2
    with pytest.raises(ValueError):
        summarize(hand_record(), warmup=4)


def test_t_interval_by_hand():
    ci = t_interval([1.0, 2.0, 3.0, 4.0])
    hw = stats.t.ppf(0.975, 3) * np.std([1, 2, 3, 4], ddof=1) / 2
    assert ci.mean == 2.5 and ci.half_width == pytest.approx(hw)
    assert ci.contains(2.5) and not ci.contains(2.5 + hw * 1.01)
    assert t_interval([5.0]).half_width == 0.0


def test_aggregate_and_paired():
    base = [{"seed": s, "x": v} for s, v in enumerate([10.0, 20.0, 30.0])]
    other = [{"seed": s, "x": v} for s, v in enumerate([11.0, 21.5, 30.5])]
    res = [
        {"policy": "a", **aggregate([{"x": r["x"]} for r in base]), "replications": base},
        {"policy": "b", **aggregate([{"x": r["x"]} for r in other]), "replications": other},
    ]
    t2 = stats.t.ppf(0.975, 2)
    assert res[0]["x"] == 20.0 and res[0]["ci95"]["x"]["half_width"] == pytest.approx(t2 * 10.0 / np.sqrt(3))
    paired_differences(res, ["x"])
    d = res[1]["paired"]["x"]
    # per-seed differences 1.0, 1.5, 0.5: mean 1, sd 0.5
    assert d["mean"] == pytest.approx(1.0) and d["half_width"] == pytest.approx(t2 * 0.5 / np.sqrt(3))
    # the paired interval is far tighter than either marginal one
    assert d["half_width"] < res[0]["ci95"]["x"]["half_width"] / 5
    assert res[1]["paired"]["baseline"] == "a" and "paired" not in res[0]


def test_pareto_efficient_by_hand():
    from analysis.pareto import pareto_efficient

    # (AoI, power, regret): row 1 is dominated by row 0; rows 2 and 3 trade off; row 4 equals row 0
    costs = [[10, 1.0, 5], [11, 1.0, 6], [8, 2.0, 5], [12, 0.5, 9], [10, 1.0, 5]]
    assert pareto_efficient(costs).tolist() == [True, False, True, True, True]
    assert pareto_efficient([[1.0, 2.0]]).tolist() == [True]
    with pytest.raises(ValueError, match="shape"):
        pareto_efficient([1.0, 2.0])


def test_compare_figure_says_which_replication_its_curves_are():
    from analysis.experiment import run_replications
    from analysis.plots import compare_figure, plt

    res = [run_replications("paper", p, 60, 7, 2, keep_series="first") for p in ("random", "tdma")]
    fig = compare_figure(res, "t")
    assert all(ax.get_xlabel() == "slot t (first replication, seed 7)" for ax in fig.axes[3:])
    plt.close(fig)


def test_t_quantile_is_students():
    from analysis.confidence import t_quantile

    assert t_quantile(0.975, 4) == pytest.approx(stats.t.ppf(0.975, 4), rel=1e-12)
    assert t_quantile(0.995, 9) == pytest.approx(3.2498355, rel=1e-6)  # the table value


def test_a_single_run_does_not_import_scipy_stats_or_networkx():
    """Start-up stays short: `simulate -n 100` needs neither (issue: 0.6 s of it was scipy.stats)."""
    import subprocess
    import sys

    code = ("import sys; from desim_cli.main import main; main(['simulate', '-s', 'paper', '-p', 'random', "
            "'-n', '50', '--json']); print(sorted(m for m in ('scipy.stats', 'networkx', 'torch') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120).stdout
    assert out.strip().splitlines()[-1] == "[]", out


def test_bench_reports_both_models_and_the_time_inside_the_policy():
    from analysis.bench import bench

    r = bench("paper", "greedy", slots=300, repeats=1, naive_slots=100)
    assert r["ratio"] == pytest.approx(r["slots_per_s"] / r["naive_slots_per_s"])
    # the policy ran inside both timings, and each model's time inside it is part of that model's slot time
    assert 0 < r["policy_us_per_slot"] < r["us_per_slot"]
    naive_us = 1e6 / r["naive_slots_per_s"]
    assert 0 < r["naive_policy_us_per_slot"] < naive_us
    assert r["ratio_without_policy"] == pytest.approx(
        (naive_us - r["naive_policy_us_per_slot"]) / (r["us_per_slot"] - r["policy_us_per_slot"]))
    alone = bench("paper", "greedy", slots=300, repeats=1, reference=False)
    assert alone["ratio"] is None and alone["ratio_without_policy"] is None and alone["policy_us_per_slot"] > 0


def test_nested_takes_the_training_seed_as_the_unit():
    """Two training seeds, each evaluated on seeds 5 and 6: the mean of the seeds' means, the t-interval over
    those two means, and per evaluation seed the mean over training seeds (for pairing with a baseline)."""
    import numpy as np

    from analysis.confidence import aggregate, nested, t_interval

    def result(ages):
        out = aggregate([{"ergodic_age": a} for a in ages])
        out["replications"] = [{"seed": s, "ergodic_age": a} for s, a in zip((5, 6), ages, strict=True)]
        out["_curves"] = {"avg_age": np.array([[a, a] for a in ages])}
        return out

    pooled = nested([result([10.0, 12.0]), result([14.0, 18.0])], [0, 1])
    assert pooled["per_training_seed"] == {"ergodic_age": [11.0, 16.0]}
    assert pooled["ergodic_age"] == 13.5
    assert pooled["ci95"]["ergodic_age"]["half_width"] == t_interval([11.0, 16.0]).half_width  # 12.706 x 2.5
    assert pooled["ci95"]["ergodic_age"]["half_width"] == pytest.approx(12.7062 * 2.5, rel=1e-4)
    assert pooled["replications"] == [{"seed": 5, "ergodic_age": 12.0}, {"seed": 6, "ergodic_age": 15.0}]
    assert pooled["_curves"]["avg_age"].shape == (4, 2) and pooled["training_seeds"] == [0, 1]
    one = nested([result([10.0, 12.0])], [3])
    assert one["ergodic_age"] == 11.0 and one["training_seeds"] == [3] and "per_training_seed" not in one
    with pytest.raises(ValueError, match="same seeds"):
        other = result([1.0, 2.0])
        other["replications"][0]["seed"] = 9
        nested([result([10.0, 12.0]), other], [0, 1])
