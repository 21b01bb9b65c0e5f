"""paper_figures.claims on synthetic summaries with known answers: orderings, tolerances, the check's exit."""

from __future__ import annotations

import copy
import zlib

import numpy as np
import pytest

from paper_figures import claims
from paper_figures.claims import (
    CLAIMS,
    EXPECTED_TO_HOLD,
    FAILS,
    HOLDS,
    NA,
    Less,
    check_failures,
    judge_all,
)
from paper_figures.report import check

SEEDS = list(range(1000, 1010))
NOISE = np.random.default_rng(0).normal(0.0, 1.0, len(SEEDS))  # common random numbers: one traffic per seed
NOISE -= NOISE.mean()  # so an entry's mean is exactly the one asked for


def entry(age, regret=300.0, power=0.08e-9, reward=-20.0, trained=True, spread=1.0) -> dict:
    """A policy's summary entry: each metric its mean plus the seed's shared noise (paired across policies)."""
    means = {"ergodic_age": age, "accumulative_regret": regret, "ergodic_power_w": power, "mean_reward": reward}
    out = {"seeds": SEEDS, "per_seed": {}, "training_seeds": [0] if trained else []}
    for m, mu in means.items():
        scale = {"ergodic_age": 0.5, "accumulative_regret": 20.0, "ergodic_power_w": 0.005e-9, "mean_reward": 0.5}[m]
        # the seed's traffic moves every policy alike; each policy adds a little of its own
        own = np.random.default_rng(zlib.crc32(f"{m} {mu!r}".encode())).normal(0.0, 0.05 * scale, len(SEEDS))
        own -= own.mean()
        vals = mu + spread * scale * NOISE + own
        out["per_seed"][m] = vals.tolist()
        out[m] = {"mean": float(vals.mean()), "ci95": {"half_width": 1.0}, "minus_rw": None}
    return out


def fig8_summary() -> dict:
    """The quick run's Fig. 8 as docs/REPRODUCTION.md describes it."""
    return {"profile": "quick", "scenario": "paper", "zeta": [25.0, 500.0], "slots": 4000, "policies": {
        "RW": entry(17.5, 2400, 0.119e-9, -50.4, trained=False),
        "TDMA": entry(14.6, 2380, 0.061e-9, -45.9, trained=False),
        "greedy-AoI (FA)": entry(13.2, 727, 0.075e-9, -24.1, trained=False),
        "greedy-genie": entry(12.5, 0.0, 0.077e-9, -14.4, trained=False),
        "FA-DRL": entry(14.0, 265, 0.086e-9, -19.5),
        "LSTM-DRL": entry(14.05, 278, 0.1189e-9, -20.3),  # power level with RW's (one training seed)
        "genie-DRL": entry(13.2, 0.0, 0.063e-9, -14.7),
        "Bayes-DRL": entry(13.9, 262, 0.087e-9, -19.3),
    }}


GRID = ((0.0, 0.0), (0.0, 1000.0), (25.0, 500.0), (100.0, 0.0), (100.0, 1000.0))
#: (AoI, power nW, regret) per setting: the quick run's shape, (0, 0) and (25, 500) level in AoI
FIG9 = {"FA-DRL": ((14.3, 0.160, 1551), (15.3, 0.306, 240), (14.3, 0.084, 255), (16.1, 0.016, 3146), (16.9, 0.056, 271)),
        "LSTM-DRL": ((14.4, 0.204, 1385), (15.2, 0.322, 239), (14.4, 0.114, 287), (16.5, 0.019, 3019),
                     (16.9, 0.056, 256))}


def fig9_summary() -> dict:
    points = {f"{lab} ({z[0]:g}, {z[1]:g})": entry(a, r, p * 1e-9)
              for lab, rows in FIG9.items() for z, (a, p, r) in zip(GRID, rows, strict=True)}
    return {"settings": [list(z) for z in GRID], "replications": 10, "slots": 4000, "points": points,
            "baselines": {"RW": entry(18.0, 2324, 0.116e-9, trained=False)}}


def probe(acc, confusion, mse_prev=0.0001, mse_now=0.048) -> dict:
    return {"accuracy": acc, "confusion": confusion, "mse_vs_previous_state": mse_prev, "mse_vs_current_state": mse_now,
            "slots": 20000, "train_slots": 10000, "devices": 10, "active": {"precision": 0.94, "recall": 0.945}}


def table2_summary() -> dict:
    markov = {"fa": probe(0.9441, [[4490, 260], [300, 4950]]), "bayes": probe(0.9441, [[4490, 260], [300, 4950]]),
              "lstm": probe(0.9440, [[4490, 260], [300, 4950]])}
    det = {"fa": probe(0.9422, [[4500, 300], [278, 4922]]), "bayes": probe(0.9422, [[4500, 300], [278, 4922]]),
           "lstm": probe(0.9949, [[4780, 20], [31, 5169]])}
    return {"probes": markov, "regimes": {"paper": markov, "paper, deterministic holding": det}}


def curve(first_below):
    return {"first_scored_slot": 1, "mse_first_scored_slot": 0.002, "mse_at_claim_slot": 0.0001,
            "mean_mse_from_claim_slot": 0.0001, "share_of_slots_below_from_claim_slot": 1.0,
            "first_slot_staying_below": first_below}


def fig4a_summary() -> dict:
    now = {**curve(None), "mse_at_claim_slot": 0.049, "mean_mse_from_claim_slot": 0.049,
           "share_of_slots_below_from_claim_slot": 0.0}
    return {"claim_slot": 12, "threshold": 0.005, "slots": 60, "traces": 2000,
            "D=10": {"vs S(t-1)": curve(1), "vs S(t)": now}, "D=7": {"vs S(t-1)": curve(1), "vs S(t)": now},
            "lstm": {"epochs": 24, "best_epoch": 14, "best_val_loss": 0.185}}


def table3_summary() -> dict:
    means = [-11184, -8537, -4975, -4411, -4173, -3958]
    blocks = [{"mean": means[0], "sd": 0.0, "n": 1}] + [{"mean": m, "sd": 400.0, "n": 30} for m in means[1:]]
    return {"checkpoints": [1, 30, 60, 90, 120, 150], "episodes": 150,
            "rewards": {a: list(means) for a in ("FA-DRL", "LSTM-DRL")},
            "blocks": {a: copy.deepcopy(blocks) for a in ("FA-DRL", "LSTM-DRL")}}


def fig4b_summary() -> dict:
    return {"slots": 200, "seed": 1000, "policies": {
        "FA-DRL": {"lower_half_share_per_uav": [1.0, 1.0], "share_of_services_to_lower_devices": 0.978, "mean_aoi": 21.9},
        "greedy-AoI (FA)": {"lower_half_share_per_uav": [0.92, 0.27], "share_of_services_to_lower_devices": 0.535,
                            "mean_aoi": 5.1}}}


@pytest.fixture
def summaries() -> dict:
    return {"fig4a": fig4a_summary(), "fig4b": fig4b_summary(), "fig8": fig8_summary(), "fig9": fig9_summary(),
            "table2": table2_summary(), "table3": table3_summary()}


def verdicts(s: dict) -> dict[str, claims.Verdict]:
    return {r.claim.key: r.verdict for r in judge_all(s)}


def test_the_declarations_agree():
    keys = [c.key for c in CLAIMS]
    assert len(keys) == len(set(keys))
    assert EXPECTED_TO_HOLD <= set(keys)
    for c in CLAIMS:  # a claim expected not to hold says why; one expected to hold needs no excuse
        assert bool(c.why) != c.expected, c.key


def test_a_run_like_the_documented_one_passes_the_check(summaries):
    """The synthetic run has one training seed (paired evaluation seeds are the unit): on it the claims that
    the documented run's 3 training seeds leave within noise (claims.SEED_SPREAD) hold too."""
    v = verdicts(summaries)
    one_seed = {c.key for c in CLAIMS if c.why == claims.SEED_SPREAD} | {"fig8.aoi.within_10pc_of_genie"}
    assert len(one_seed) == 4
    assert {k for k, x in v.items() if x.verdict == HOLDS} == EXPECTED_TO_HOLD | one_seed, \
        {k: x.reason for k, x in v.items()}
    assert all(x.verdict == FAILS for k, x in v.items() if k not in EXPECTED_TO_HOLD | one_seed)
    text, rc = check(summaries)
    assert rc == 0 and "FAILED" not in text
    assert text.count("\n| ") == len(CLAIMS) + 1  # one row per claim under the header and rule


def test_a_claim_expected_to_hold_that_fails_fails_the_check(summaries):
    s = copy.deepcopy(summaries)
    s["fig8"]["policies"]["FA-DRL"] = entry(18.5, 265, 0.086e-9, -19.5)  # FA-DRL now ages more than RW
    v = verdicts(s)["fig8.aoi.fa_below_rw"]
    assert v.verdict == FAILS and "reversed" in v.reason and "rests on one training seed (0)" in v.reason
    text, rc = check(s)
    assert rc == 1 and "FAILED: fig8.aoi.fa_below_rw" in text
    # 18.5 is also beyond 1.1x genie-DRL's 13.2, a claim not expected to hold: it fails without failing the check
    assert [r.claim.key for r in check_failures(judge_all(s))] == ["fig8.aoi.fa_below_rw"]
    assert verdicts(s)["fig8.aoi.within_10pc_of_genie"].verdict == FAILS


def test_a_claim_expected_not_to_hold_that_holds_does_not_fail_the_check(summaries):
    s = copy.deepcopy(summaries)
    s["fig8"]["policies"]["LSTM-DRL"] = entry(13.0, 200, 0.07e-9, -19.0)  # LSTM-DRL now beats FA-DRL everywhere
    v = verdicts(s)
    assert v["fig8.aoi.lstm_below_fa"].verdict == HOLDS and v["fig8.power.lstm_below_rw"].verdict == HOLDS
    text, rc = check(s)
    assert rc == 0 and "it holds on this run" in text


def test_an_ordering_inside_the_noise_fails_as_within_noise():
    e = {"A": entry(14.00, trained=True), "B": entry(14.01, trained=True, spread=1.0)}
    e["B"]["per_seed"]["ergodic_age"] = (np.asarray(e["A"]["per_seed"]["ergodic_age"])
                                         + np.where(np.arange(10) % 2, 0.5, -0.48)).tolist()
    v = claims.ordering(e, [Less("ergodic_age", "A", "B")])
    assert v.verdict == FAILS and "within noise" in v.reason and "10 paired evaluation seeds" in v.reason


def test_an_ordering_clear_of_the_noise_holds_and_names_its_closest_interval():
    e = {"A": entry(13.0), "B": entry(14.0), "C": entry(17.0, trained=False)}
    v = claims.ordering(e, [Less("ergodic_age", "A", "B"), Less("ergodic_age", "B", "C")])
    assert v.verdict == HOLDS
    assert v.ours == "A 13.00 < B 14.00 < C 17.00"
    assert v.reason.startswith("all 2 intervals clear 0, the closest: B − A = 1.00")


def test_missing_policies_seeds_or_intervals_are_not_applicable():
    e = {"A": entry(13.0), "B": entry(14.0)}
    assert claims.ordering(e, [Less("ergodic_age", "A", "Z")]).reason == "not in the run: Z"
    other = copy.deepcopy(e)
    other["B"]["seeds"] = [s + 1 for s in SEEDS]
    assert "not evaluated on the same seeds" in claims.ordering(other, [Less("ergodic_age", "A", "B")]).reason
    one = {k: {**v, "seeds": [1000], "per_seed": {m: x[:1] for m, x in v["per_seed"].items()}} for k, v in e.items()}
    v = claims.ordering(one, [Less("ergodic_age", "A", "B")])
    assert v.verdict == NA and "one evaluation seed: no interval" in v.reason
    bare = {k: {m: x for m, x in v.items() if m != "per_seed"} for k, v in e.items()}
    assert claims.ordering(bare, [Less("ergodic_age", "A", "B")]).verdict == NA


def test_several_training_seeds_are_the_unit_when_the_summaries_have_them():
    a, b, rw = entry(13.0), entry(13.5), entry(17.0, trained=False)
    for e, vals in ((a, [13.0, 13.4, 12.8]), (b, [13.5, 13.2, 13.9])):
        e["training_seeds"] = [0, 1, 2]
        e["per_training_seed"] = {"ergodic_age": vals}
    v = claims.ordering({"A": a, "RW": rw}, [Less("ergodic_age", "A", "RW")])
    assert v.verdict == HOLDS and "3 training seeds (0, 1, 2)" in v.reason  # a baseline enters with its mean
    v = claims.ordering({"A": a, "B": b}, [Less("ergodic_age", "A", "B")])
    assert v.verdict == FAILS and "within noise" in v.reason and "training seeds" in v.reason  # seed 1 reverses it
    d, unit = claims.differences(a, b, "ergodic_age")
    assert d.tolist() == pytest.approx([0.5, -0.2, 1.1]) and unit.startswith("3 training seeds")
    _, unit = claims.differences(a, b, "accumulative_regret")  # no per-training-seed values for this metric
    assert unit == "10 paired evaluation seeds; training seeds 0, 1, 2 without per-training-seed values"


def test_a_factor_compares_against_a_multiple():
    e = {"FA-DRL": entry(14.0), "genie-DRL": entry(13.17)}
    v = claims.ordering(e, [Less("ergodic_age", "FA-DRL", "genie-DRL", 1.1)])
    assert v.verdict == HOLDS and "1.06x genie-DRL's 13.17" in v.ours and "1.1 × genie-DRL − FA-DRL" in v.reason
    e["FA-DRL"] = entry(15.0)
    assert claims.ordering(e, [Less("ergodic_age", "FA-DRL", "genie-DRL", 1.1)]).verdict == FAILS


def test_fig4a_mse_after_12_slots(summaries):
    s = copy.deepcopy(summaries)
    judge = claims.fa_mse_after_12(10, "vs S(t-1)")
    assert judge(s).verdict == HOLDS and "from slot 1 on" in judge(s).reason
    s["fig4a"]["D=10"]["vs S(t-1)"]["first_slot_staying_below"] = 13
    assert judge(s).verdict == FAILS
    s["fig4a"]["D=10"]["vs S(t-1)"]["first_slot_staying_below"] = 12
    assert judge(s).verdict == HOLDS
    assert claims.fa_mse_after_12(10, "vs S(t)")(s).reason.startswith("the mean MSE never stays below 0.5 %")
    assert claims.fa_mse_after_12(5, "vs S(t)")(s).verdict == NA
    assert claims.fa_mse_after_12(10, "vs S(t)")({}).reason == "no fig4a_summary.json in the run"


def test_table2_tolerances(summaries):
    s = copy.deepcopy(summaries)
    assert claims.lstm_accuracy(s).verdict == HOLDS and claims.lstm_accuracy(s).ours == "94.40 %"
    s["table2"]["probes"]["lstm"]["accuracy"] = 0.929  # 1.1 pp from the paper's 94 %
    assert claims.lstm_accuracy(s).verdict == FAILS
    assert claims.lstm_confusion(s).verdict == HOLDS  # (44.9 2.6; 3.0 49.5): 3.5 per 100 at most
    s["table2"]["probes"]["lstm"]["confusion"] = [[4000, 750], [300, 4950]]  # 7.5 missed per 100
    v = claims.lstm_confusion(s)
    assert v.verdict == FAILS and "8.0 per 100" in v.reason  # 40 found of the paper's 48
    assert claims.lstm_beats_fa("nothing-like-it")(s).verdict == NA


def test_table3_trend(summaries):
    s = copy.deepcopy(summaries)
    assert claims.reward_rises(s).verdict == HOLDS and "rises at every row" in claims.reward_rises(s).reason
    s["table3"]["blocks"]["LSTM-DRL"][-1] = {"mean": -11000.0, "sd": 4000.0, "n": 30}  # inside the noise of episode 1
    v = claims.reward_rises(s)
    assert v.verdict == FAILS and v.reason.startswith("LSTM-DRL:")
    del s["table3"]["blocks"]
    assert claims.reward_rises(s).verdict == NA


def test_fig9_needs_every_setting_and_each_predictor(summaries):
    s = copy.deepcopy(summaries)
    key = "fig9.aoi.zero_zero_lowest"
    v = verdicts(s)[key]
    assert v.verdict == FAILS and "within noise" in v.reason and "2 of 8" in v.reason  # level with (25, 500)
    s["fig9"]["points"]["FA-DRL (25, 500)"] = entry(14.9, 255, 0.084e-9)
    s["fig9"]["points"]["LSTM-DRL (25, 500)"] = entry(14.0, 287, 0.114e-9)  # below (0, 0)'s 14.4 for LSTM-DRL
    v = verdicts(s)[key]
    assert v.verdict == FAILS and "LSTM-DRL (0, 0) < LSTM-DRL (25, 500) reversed" in v.reason and "1 of 8" in v.reason
    s["fig9"]["points"]["LSTM-DRL (25, 500)"] = entry(14.8, 287, 0.114e-9)
    assert verdicts(s)[key].verdict == HOLDS
    del s["fig9"]["points"]["FA-DRL (100, 0)"]
    v = verdicts(s)[key]
    assert v.verdict == NA and v.reason == "not in the run: FA-DRL (100, 0)"
    assert verdicts({})[key].reason == "no fig9_summary.json in the run"
