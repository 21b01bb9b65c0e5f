"""The paper's claims, judged on a figures run's summaries: each one holds, fails or is n/a, with the reason.

A claim pairs the paper's statement and number with a judge, a pure function
of the run's summaries ``{"fig8": <fig8_summary.json>, ...}`` returning a
:class:`Verdict`. :data:`EXPECTED_TO_HOLD` is the one list of the claims
docs/REPRODUCTION.md says hold: ``desim-uav figures --check OUT`` fails (exit
1) when one of them does not; every other claim is reported with the reason
ours differs (:attr:`Claim.why`) and never fails the check.

Orderings of learned policies (Figs. 8, 9) are judged on 95 % t-intervals of
per-unit differences, and hold only when the interval clears 0 in the
claimed direction. The unit is the training seed where both sides were
trained with several (a summary's ``per_training_seed`` values, aligned with
``training_seeds``); otherwise the evaluation seed, paired under common random
numbers (``per_seed`` values, aligned with ``seeds``), and the row says that
the agents rest on one training seed. A claim about a non-learned quantity
(Fig. 4a's MSE, Table II) is judged against the tolerance named in its row.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from analysis.confidence import t_interval

HOLDS, FAILS, NA = "holds", "fails", "n/a"
LEVEL = 0.95
#: Table II tolerances: the paper prints the accuracy to the percent and the confusion matrix per 100 instants
ACCURACY_TOLERANCE_PP = 1.0
CONFUSION_TOLERANCE = 5.0
#: "convergence occurs after about 20 epochs": the best (early-stopping) epoch within a factor of 2
LSTM_EPOCHS = (20, 2.0)
#: Fig. 8: the DRL agents' AoI within 10 % of genie-DRL's
GENIE_FACTOR = 1.1

#: the claims docs/REPRODUCTION.md says hold on the quick profile (the others are reported, with why)
SEED_SPREAD = ("every mean lies in the claimed order, but across the quick profile's 3 training seeds (t quantile "
               "4.30) one comparison's interval still contains 0: the agents at the settings away from (25, 500) "
               "differ from seed to seed by as much as the effect")
EXPECTED_TO_HOLD = frozenset({
    "fig4a.mse_after_12.previous.D=10", "fig4a.mse_after_12.previous.D=7", "fig4a.lstm_epochs",
    "table2.lstm_accuracy", "table2.lstm_confusion", "table2.lstm_beats_fa.deterministic",
    "fig4b.lower_half",
    "fig8.aoi.fa_below_rw", "fig8.aoi.lstm_below_rw",
    "fig8.regret.drl_below_rw", "fig8.regret.genie_below_drl", "fig8.power.fa_below_rw",
    "fig8.reward.drl_above_greedy",
    "table3.reward_rises",
})


@dataclass(frozen=True)
class Verdict:
    verdict: str
    """:data:`HOLDS`, :data:`FAILS` or :data:`NA`"""
    ours: str
    reason: str


@dataclass(frozen=True)
class Claim:
    key: str
    figure: str
    text: str
    paper: str
    judge: Callable[[dict], Verdict]
    why: str = ""
    """for a claim not in :data:`EXPECTED_TO_HOLD`: why ours differs"""

    @property
    def expected(self) -> bool:
        return self.key in EXPECTED_TO_HOLD


@dataclass(frozen=True)
class Row:
    claim: Claim
    verdict: Verdict

    @property
    def breaks_the_check(self) -> bool:
        """A claim REPRODUCTION says holds, and it fails."""
        return self.claim.expected and self.verdict.verdict == FAILS


# --- numbers ---------------------------------------------------------------------------------------------

def num(x: float, digits: int = 2) -> str:
    """``x`` with ``digits`` decimals, thousands grouped by a space, a true minus sign (as the docs print)."""
    return f"{x:,.{digits}f}".replace(",", " ").replace("-", "−")


def pct(x: float, digits: int = 2) -> str:
    return f"{num(100 * x, digits)} %"


#: metric -> (display name, scale, decimals)
METRICS = {
    "ergodic_age": ("AoI", 1.0, 2),
    "accumulative_regret": ("regret", 1.0, 0),
    "ergodic_power_w": ("power (nW)", 1e9, 3),
    "mean_reward": ("reward", 1.0, 2),
}


def show(metric: str, x: float) -> str:
    _, scale, digits = METRICS[metric]
    return num(scale * x, digits)


# --- paired orderings --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Less:
    """``small`` < ``factor`` x ``large`` in ``metric`` (entries named as in the summary)."""

    metric: str
    small: str
    large: str
    factor: float = 1.0


def _training_values(entry: dict, metric: str) -> dict | None:
    seeds = entry.get("training_seeds") or []
    vals = (entry.get("per_training_seed") or {}).get(metric)
    if len(seeds) >= 2 and vals is not None and len(vals) == len(seeds):
        return dict(zip(seeds, vals, strict=True))
    return None


def differences(a: dict, b: dict, metric: str, factor: float = 1.0) -> tuple[np.ndarray, str] | str:
    """Per-unit values of ``factor * b - a`` and the unit's description, or why there are none.

    Across training seeds where a learned side has several (a side without
    training seeds, a baseline, enters with its mean); else across paired
    evaluation seeds.
    """
    ta, tb = _training_values(a, metric), _training_values(b, metric)
    learned_a, learned_b = bool(a.get("training_seeds")), bool(b.get("training_seeds"))
    if (ta or tb) and (ta or not learned_a) and (tb or not learned_b):
        seeds = sorted(set(ta or tb) & set(tb or ta))
        if len(seeds) >= 2:
            va = [ta[s] for s in seeds] if ta else [a[metric]["mean"]] * len(seeds)
            vb = [tb[s] for s in seeds] if tb else [b[metric]["mean"]] * len(seeds)
            return factor * np.asarray(vb) - np.asarray(va), f"{len(seeds)} training seeds ({', '.join(map(str, seeds))})"
    pa, pb = (a.get("per_seed") or {}).get(metric), (b.get("per_seed") or {}).get(metric)
    if pa is None or pb is None:
        return "no per-seed values in the summary"
    if a.get("seeds") != b.get("seeds") or len(pa) != len(pb):
        return "the two were not evaluated on the same seeds"
    if len(pa) < 2:
        return "one evaluation seed: no interval"
    trained = sorted({s for e in (a, b) for s in e.get("training_seeds") or []})
    several = any(len(e.get("training_seeds") or []) > 1 for e in (a, b))
    unit = f"{len(pa)} paired evaluation seeds"
    if several:
        unit += f"; training seeds {', '.join(map(str, trained))} without per-training-seed values"
    elif len(trained) == 1:
        unit += f"; rests on one training seed ({trained[0]})"
    elif trained:
        unit += f"; rests on one training seed each ({', '.join(map(str, trained))})"
    return factor * np.asarray(pb) - np.asarray(pa), unit


def ordering(entries: dict, comparisons: list[Less], ours: Callable[[dict], str] | None = None) -> Verdict:
    """Holds when every comparison's 95 % interval of ``factor * large - small`` lies above 0."""
    missing = sorted({n for c in comparisons for n in (c.small, c.large) if n not in entries})
    if missing:
        return Verdict(NA, "—", f"not in the run: {', '.join(missing)}")
    text = ours(entries) if ours else chain_text(entries, comparisons)
    judged = []
    for c in comparisons:
        d = differences(entries[c.small], entries[c.large], c.metric, c.factor)
        if isinstance(d, str):
            return Verdict(NA, text, f"{_name(c)}: {d}")
        judged.append((c, t_interval(d[0], LEVEL), d[1]))
    bad = [j for j in judged if not j[1].low > 0]
    if not bad:
        c, ci, units = min(judged, key=lambda j: j[1].low / (abs(j[1].mean) or 1.0))
        lead = "" if len(judged) == 1 else f"all {len(judged)} intervals clear 0, the closest: "
        return Verdict(HOLDS, text, f"{lead}{_interval(c, ci)} ({units})")
    reversed_ = [j for j in bad if j[1].high < 0]
    c, ci, units = (reversed_ or bad)[0]
    how = "reversed" if reversed_ else "within noise"
    count = "" if len(judged) == 1 else f"{len(bad)} of {len(judged)} not established; "
    return Verdict(FAILS, text, f"{count}{_name(c)} {how}: {_interval(c, ci)} ({units})")


def _name(c: Less) -> str:
    big = c.large if c.factor == 1.0 else f"{c.factor:g} × {c.large}"
    return f"{c.small} < {big}"


def _interval(c: Less, ci) -> str:
    big = c.large if c.factor == 1.0 else f"{c.factor:g} × {c.large}"
    return (f"{big} − {c.small} = {show(c.metric, ci.mean)}, 95 % CI "
            f"[{show(c.metric, ci.low)}, {show(c.metric, ci.high)}]")


def chain_text(entries: dict, comparisons: list[Less]) -> str:
    """The means in the claimed order with the relation they show: 'genie-DRL 0 < LSTM-DRL 278 > FA-DRL 265'."""
    parts: list[str] = []
    prev: Less | None = None
    for c in comparisons:
        small, large = entries[c.small][c.metric]["mean"], entries[c.large][c.metric]["mean"]
        if c.factor != 1.0:
            parts.append(f"{c.small} {show(c.metric, small)} = {small / large:.2f}x {c.large}'s {show(c.metric, large)}")
            prev = None
            continue
        rel = "<" if small < large else ">" if small > large else "="
        if prev is not None and prev.large == c.small and prev.metric == c.metric:
            parts[-1] += f" {rel} {c.large} {show(c.metric, large)}"
        else:
            parts.append(f"{c.small} {show(c.metric, small)} {rel} {c.large} {show(c.metric, large)}")
        prev = c
    return "; ".join(parts)


# --- the summaries' entries ------------------------------------------------------------------------------

def fig8_entries(summaries: dict) -> dict:
    return summaries.get("fig8", {}).get("policies", {})


def fig9_entries(summaries: dict) -> dict:
    f9 = summaries.get("fig9", {})
    return {**f9.get("points", {}), **f9.get("baselines", {})}


def setting(label: str, z: tuple[float, float]) -> str:
    """A Fig. 9 point's name: 'FA-DRL (0, 1000)'."""
    return f"{label} ({z[0]:g}, {z[1]:g})"


def _missing(name: str) -> Verdict:
    return Verdict(NA, "—", f"no {name}_summary.json in the run")


# --- Fig. 4a and Table II ---------------------------------------------------------------------------------

def fa_mse_after_12(devices: int, reading: str) -> Callable[[dict], Verdict]:
    def judge(summaries: dict) -> Verdict:
        f4a = summaries.get("fig4a")
        if not f4a:
            return _missing("fig4a")
        s = f4a.get(f"D={devices}", {}).get(reading)
        if not s:
            return Verdict(NA, "—", f"D = {devices}, {reading}: not in fig4a_summary.json")
        slot, thr, last = f4a["claim_slot"], f4a["threshold"], f4a["slots"] - 1
        first = s["first_slot_staying_below"]
        ours = (f"slot {slot}: {pct(s['mse_at_claim_slot'])}; slots {slot}–{last}: mean "
                f"{pct(s['mean_mse_from_claim_slot'])}, {pct(s['share_of_slots_below_from_claim_slot'], 0)} of them "
                f"below {pct(thr, 1)}; slot {s['first_scored_slot']}: {pct(s['mse_first_scored_slot'])}")
        basis = f"mean of {f4a['traces']} traces"
        if first is None:
            return Verdict(FAILS, ours, f"the mean MSE never stays below {pct(thr, 1)} ({basis})")
        verdict = HOLDS if first <= slot else FAILS
        return Verdict(verdict, ours, f"the mean MSE stays below {pct(thr, 1)} from slot {first} on ({basis})")
    return judge


def lstm_epochs(summaries: dict) -> Verdict:
    s = summaries.get("fig4a", {}).get("lstm")
    if not s:
        return _missing("fig4a")
    target, factor = LSTM_EPOCHS
    ours = f"best validation loss at epoch {s['best_epoch']} of {s['epochs']} (early stopping)"
    ok = target / factor <= s["best_epoch"] <= target * factor
    return Verdict(HOLDS if ok else FAILS, ours,
                   f"best epoch {'within' if ok else 'outside'} {target / factor:g}–{target * factor:g} "
                   f"(a factor of {factor:g} of {target}); one training seed")


def per100(confusion) -> np.ndarray:
    c = np.asarray(confusion, dtype=float)
    return 100 * c / c.sum()


def show_confusion(confusion) -> str:
    c = per100(confusion)
    return f"({c[0, 0]:.1f} {c[0, 1]:.1f}; {c[1, 0]:.1f} {c[1, 1]:.1f})"


PAPER_CONFUSION = np.array([[48.0, 2.0], [4.0, 46.0]])
PAPER_ACCURACY = 0.94


def _probes(summaries: dict) -> dict | None:
    return summaries.get("table2", {}).get("probes")


def lstm_accuracy(summaries: dict) -> Verdict:
    kp = _probes(summaries)
    if not kp or "lstm" not in kp:
        return _missing("table2")
    acc = kp["lstm"]["accuracy"]
    gap = 100 * abs(acc - PAPER_ACCURACY)
    ok = gap <= ACCURACY_TOLERANCE_PP
    return Verdict(HOLDS if ok else FAILS, pct(acc),
                   f"{num(gap)} pp from the paper's, {'within' if ok else 'beyond'} the tolerance of "
                   f"{ACCURACY_TOLERANCE_PP:g} pp (one trace, {_scored(kp['lstm'])})")


def _scored(probe: dict) -> str:
    n = probe.get("slots", 0) - probe.get("train_slots", 0)
    return f"{num(n, 0)} scored slots" if n > 0 else "scored on the trace's second part"


def lstm_confusion(summaries: dict) -> Verdict:
    kp = _probes(summaries)
    if not kp or "lstm" not in kp:
        return _missing("table2")
    c = per100(kp["lstm"]["confusion"])
    worst = float(np.max(np.abs(c - PAPER_CONFUSION)))
    ok = worst <= CONFUSION_TOLERANCE
    active = c[0].sum()
    return Verdict(HOLDS if ok else FAILS, show_confusion(kp["lstm"]["confusion"]),
                   f"the largest cell is {num(worst, 1)} per 100 from the paper's (tolerance {CONFUSION_TOLERANCE:g}); "
                   f"active instants {num(active, 1)} of 100 against the paper's 50")


def lstm_beats_fa(regime: str | None) -> Callable[[dict], Verdict]:
    """The LSTM's accuracy above the FA's on the profile's traffic (None) or on a Table II regime (a label's word)."""
    def judge(summaries: dict) -> Verdict:
        kp = _probes(summaries)
        if not kp:
            return _missing("table2")
        if regime is not None:
            found = [v for k, v in summaries["table2"].get("regimes", {}).items() if regime in k]
            if not found:
                return Verdict(NA, "—", f"no {regime} regime in table2_summary.json")
            kp = found[0]
        lstm, fa = kp["lstm"]["accuracy"], kp["fa"]["accuracy"]
        ours = f"accuracy: LSTM {pct(lstm)}, FA {pct(fa)}"
        ok = lstm > fa
        return Verdict(HOLDS if ok else FAILS, ours,
                       f"the LSTM {'above' if ok else 'below' if lstm < fa else 'level with'} the FA by "
                       f"{num(100 * abs(lstm - fa))} pp (one trace, {_scored(kp['lstm'])}; no interval)")
    return judge


# --- Fig. 4b and Table III --------------------------------------------------------------------------------

def lower_half(summaries: dict) -> Verdict:
    f4b = summaries.get("fig4b")
    if not f4b:
        return _missing("fig4b")
    drl = [k for k in f4b.get("policies", {}) if k.endswith("-DRL")]
    if not drl:
        return Verdict(NA, "—", "no DRL agent in fig4b_summary.json")
    v = f4b["policies"][drl[0]]
    share = v["lower_half_share_per_uav"]
    ours = (f"{drl[0]}: {', '.join(pct(s, 0) for s in share)} of the slots in the lower half (UAV 1, 2); "
            f"{pct(v['share_of_services_to_lower_devices'], 1)} of its services to the lower devices")
    ok = all(s > 0.5 for s in share)
    return Verdict(HOLDS if ok else FAILS, ours,
                   f"{'every' if ok else 'not every'} UAV spends more than half its slots in the lower half "
                   f"(one {f4b['slots']}-slot episode, one training seed; no interval)")


def reward_rises(summaries: dict) -> Verdict:
    """Every agent's last Table III row lies above episode 1 by more than the row's 95 % half-width."""
    t3 = summaries.get("table3")
    if not t3:
        return _missing("table3")
    blocks = t3.get("blocks")
    if not blocks:
        return Verdict(NA, "—", "table3_summary.json has no per-row spread (blocks)")
    marks = t3["checkpoints"]
    parts, bad, uneven = [], [], []
    for agent, rows in blocks.items():
        first, last = rows[0], rows[-1]
        parts.append(f"{agent} {num(first['mean'], 0)} → {num(last['mean'], 0)}")
        if not last["mean"] - _half_width(last) > first["mean"]:
            bad.append(agent)
        means = [r["mean"] for r in rows]
        if not all(b > a for a, b in zip(means[:-1], means[1:], strict=True)):
            uneven.append(agent)
    ours = f"episode 1 → {marks[-1]}: " + ", ".join(parts)
    every = "rises at every row" if not uneven else f"not at every row for {', '.join(uneven)}"
    where = f"last row's 95 % interval (episodes {marks[-2] + 1}–{marks[-1]})" if len(marks) > 1 else "last row"
    if bad:
        return Verdict(FAILS, ours, f"{', '.join(bad)}: the {where} does not clear episode 1; {every}; "
                       "one training seed")
    return Verdict(HOLDS, ours, f"every agent's {where} lies above episode 1; {every}; one training seed")


def _half_width(block: dict) -> float:
    """95 % t half-width of a row's mean over its ``n`` episodes (0 for one episode)."""
    from analysis.confidence import t_quantile

    n = block["n"]
    return 0.0 if n < 2 else t_quantile(0.5 + LEVEL / 2, n - 1) * block["sd"] / float(np.sqrt(n))


# --- Figs. 8 and 9 ----------------------------------------------------------------------------------------

FA, LSTM, GENIE, RW = "FA-DRL", "LSTM-DRL", "genie-DRL", "RW"


def fig8(comparisons: list[Less]) -> Callable[[dict], Verdict]:
    def judge(summaries: dict) -> Verdict:
        if "fig8" not in summaries:
            return _missing("fig8")
        return ordering(fig8_entries(summaries), comparisons)
    return judge


def fig9(pairs: Callable[[str], list[Less]], predictors=(FA, LSTM)) -> Callable[[dict], Verdict]:
    """A Fig. 9 ordering that must hold for each predictor's agents (``pairs(label)``)."""
    def judge(summaries: dict) -> Verdict:
        if "fig9" not in summaries:
            return _missing("fig9")
        comps = [c for p in predictors for c in pairs(p)]
        return ordering(fig9_entries(summaries), comps, ours=lambda e: _fig9_text(e, comps))
    return judge


def _fig9_text(entries: dict, comps: list[Less]) -> str:
    """Each named point's mean, per predictor and metric: 'FA-DRL AoI: (0, 0) 14.31, (25, 500) 14.45'."""
    groups: dict[tuple[str, str], dict[str, str]] = {}
    for c in comps:
        for name in (c.small, c.large):
            label, _, z = name.partition(" (")
            groups.setdefault((label, c.metric), {})[f"({z}"] = show(c.metric, entries[name][c.metric]["mean"])
    return "; ".join(f"{label} {METRICS[m][0]}: " + ", ".join(f"{z} {v}" for z, v in points.items())
                     for (label, m), points in groups.items())


ZERO, PROFILE_ZETA = (0.0, 0.0), (25.0, 500.0)
FIG9_GRID = ((0.0, 0.0), (0.0, 1000.0), (25.0, 500.0), (100.0, 0.0), (100.0, 1000.0))


def _lowest(metric: str, best: tuple[float, float]) -> Callable[[str], list[Less]]:
    return lambda p: [Less(metric, setting(p, best), setting(p, z)) for z in FIG9_GRID if z != best]


CLAIMS: tuple[Claim, ...] = (
    Claim("fig4a.mse_after_12.previous.D=10", "Fig. 4a",
          "FA MSE below 0.5 % after 12 slots, D = 10, vs P(w(t) | S(t−1))", "< 0.5 % after 12 slots",
          fa_mse_after_12(10, "vs S(t-1)")),
    Claim("fig4a.mse_after_12.previous.D=7", "Fig. 4a",
          "FA MSE below 0.5 % after 12 slots, D = 7, vs P(w(t) | S(t−1))", "< 0.5 % after 12 slots",
          fa_mse_after_12(7, "vs S(t-1)")),
    Claim("fig4a.mse_after_12.current.D=10", "Fig. 4a",
          "FA MSE below 0.5 % after 12 slots, D = 10, vs P(w(t) | S(t))", "< 0.5 % after 12 slots",
          fa_mse_after_12(10, "vs S(t)"),
          why="against P(w(t) | S(t)) the flips of slot t, which no predictor foresees, are a floor far above "
              "0.5 % on this traffic (docs/MODEL.md#mse-reference)"),
    Claim("fig4a.mse_after_12.current.D=7", "Fig. 4a",
          "FA MSE below 0.5 % after 12 slots, D = 7, vs P(w(t) | S(t))", "< 0.5 % after 12 slots",
          fa_mse_after_12(7, "vs S(t)"),
          why="as for D = 10: the flips of slot t are a floor (docs/MODEL.md#mse-reference)"),
    Claim("fig4a.lstm_epochs", "Fig. 4a", "the LSTM's loss converges after about 20 epochs", "≈ 20 epochs",
          lstm_epochs),
    Claim("table2.lstm_accuracy", "Table II", "LSTM overall accuracy", "94 %", lstm_accuracy),
    Claim("table2.lstm_confusion", "Table II",
          "LSTM confusion per 100 instants, rows actual (active, silent), columns predicted", "(48 2; 4 46)",
          lstm_confusion),
    Claim("table2.lstm_beats_fa", "Table II", "the LSTM predicts better than the FA", "yes", lstm_beats_fa(None),
          why="on Markov traffic the FA knows the model and is optimal to noise; the LSTM can only tie it"),
    Claim("table2.lstm_beats_fa.deterministic", "Table II",
          "(ours) the LSTM predicts better than the FA with deterministic event periods", "—",
          lstm_beats_fa("deterministic")),
    Claim("fig4b.lower_half", "Fig. 4b", "both UAVs spend more time near the bottom of the map", "yes (LSTM-DRL)",
          lower_half),
    Claim("fig8.aoi.fa_below_rw", "Fig. 8a", "AoI: FA-DRL below RW", "yes",
          fig8([Less("ergodic_age", FA, RW)])),
    Claim("fig8.aoi.lstm_below_rw", "Fig. 8a", "AoI: LSTM-DRL below RW", "yes",
          fig8([Less("ergodic_age", LSTM, RW)])),
    Claim("fig8.aoi.lstm_below_fa", "Fig. 8a", "AoI: LSTM-DRL below FA-DRL", "yes",
          fig8([Less("ergodic_age", LSTM, FA)]),
          why="the LSTM is no more accurate than the FA on Markov traffic (Table II), so LSTM-DRL's state is no "
              "better than FA-DRL's"),
    Claim("fig8.aoi.within_10pc_of_genie", "Fig. 8a", "AoI: FA-DRL and LSTM-DRL within 10 % of genie-DRL's",
          "(issue target)",
          fig8([Less("ergodic_age", FA, GENIE, GENIE_FACTOR), Less("ergodic_age", LSTM, GENIE, GENIE_FACTOR)]),
          why="LSTM-DRL's AoI varies with its training seed, so its interval over the quick profile's 3 seeds "
              "reaches past 1.1x genie-DRL's; FA-DRL's stays within"),
    Claim("fig8.regret.order", "Fig. 8b", "regret: genie-DRL < LSTM-DRL < FA-DRL < RW", "yes",
          fig8([Less("accumulative_regret", GENIE, LSTM), Less("accumulative_regret", LSTM, FA),
                Less("accumulative_regret", FA, RW)]),
          why="LSTM-DRL < FA-DRL is not established: with an LSTM no more accurate than the FA (Table II) the "
              "two agents waste about as much"),
    Claim("fig8.regret.drl_below_rw", "Fig. 8b", "regret: FA-DRL and LSTM-DRL below RW", "yes",
          fig8([Less("accumulative_regret", FA, RW), Less("accumulative_regret", LSTM, RW)])),
    Claim("fig8.regret.genie_below_drl", "Fig. 8b", "regret: genie-DRL below FA-DRL and LSTM-DRL", "yes",
          fig8([Less("accumulative_regret", GENIE, FA), Less("accumulative_regret", GENIE, LSTM)])),
    Claim("fig8.power.fa_below_rw", "Fig. 8c", "power: FA-DRL below RW", "yes",
          fig8([Less("ergodic_power_w", FA, RW)])),
    Claim("fig8.power.lstm_below_rw", "Fig. 8c", "power: LSTM-DRL below RW", "yes",
          fig8([Less("ergodic_power_w", LSTM, RW)]),
          why="LSTM-DRL's power varies with the training seed (0.68x to 0.98x RW on the learning ladder's three "
              "seeds, docs/PERFORMANCE.md), so its interval over the quick profile's 3 seeds contains RW's"),
    Claim("fig8.power.lstm_below_fa", "Fig. 8c", "power: LSTM-DRL below FA-DRL", "yes",
          fig8([Less("ergodic_power_w", LSTM, FA)]),
          why="the LSTM is no more accurate than the FA on Markov traffic (Table II), so LSTM-DRL has no edge "
              "to spend less than FA-DRL"),
    Claim("fig8.reward.drl_above_greedy", "Fig. 8", "reward: FA-DRL and LSTM-DRL above greedy-AoI (FA)",
          "(the training objective)",
          fig8([Less("mean_reward", "greedy-AoI (FA)", FA), Less("mean_reward", "greedy-AoI (FA)", LSTM)])),
    Claim("fig8.reward.genie_above_greedy_genie", "Fig. 8", "reward: genie-DRL above greedy-genie",
          "(the training objective)",
          fig8([Less("mean_reward", "greedy-genie", GENIE)]),
          why="at the quick profile's 60k training steps genie-DRL is level with greedy-genie at best; it beats "
              "it at 200k (docs/PERFORMANCE.md)"),
    Claim("fig9.aoi.zero_zero_lowest", "Fig. 9a", "(0, 0) gives the lowest AoI, FA-DRL and LSTM-DRL", "yes",
          fig9(_lowest("ergodic_age", ZERO)),
          why="(0, 0) against the profile's (25, 500), which weighs power and regret lightly, is within the noise "
              "of the quick profile's training seeds"),
    Claim("fig9.zero_zero_costs", "Fig. 9", "(0, 0) pays in regret and power: both above (25, 500)'s", "yes",
          fig9(lambda p: [Less("accumulative_regret", setting(p, PROFILE_ZETA), setting(p, ZERO)),
                          Less("ergodic_power_w", setting(p, PROFILE_ZETA), setting(p, ZERO))]), why=SEED_SPREAD),
    Claim("fig9.aoi.large_zeta_high", "Fig. 9a", "(100, 1000) ages more than every setting with ζ1 < 100", "yes",
          fig9(lambda p: [Less("ergodic_age", setting(p, z), setting(p, (100.0, 1000.0)))
                          for z in FIG9_GRID if z[0] < 100]), why=SEED_SPREAD),
    Claim("fig9.power.high_zeta1_lower", "Fig. 9b", "high ζ1 lowers power: (100, ζ2) below (0, ζ2), ζ2 = 0 and 1000",
          "yes", fig9(lambda p: [Less("ergodic_power_w", setting(p, (100.0, z2)), setting(p, (0.0, z2)))
                                for z2 in (0.0, 1000.0)]), why=SEED_SPREAD),
    Claim("fig9.regret.hundred_zero_lowest", "Fig. 9", "(100, 0) gives the lowest regret", "yes",
          fig9(_lowest("accumulative_regret", (100.0, 0.0))),
          why="with ζ2 = 0 regret is not priced; the paper's prose swaps ζ1 and ζ2 here (docs/MODEL.md#zeta-weights)"),
    Claim("fig9.power.zero_thousand_lower", "Fig. 9b", "(0, 1000) reduces power: below (0, 0)'s", "yes",
          fig9(lambda p: [Less("ergodic_power_w", setting(p, (0.0, 1000.0)), setting(p, ZERO))]),
          why="with ζ1 = 0 power is not priced; read with ζ1 and ζ2 swapped (docs/MODEL.md#zeta-weights) the claim is "
              "'high ζ1 lowers power', which is judged above"),
    Claim("fig9.lstm_below_fa", "Fig. 9", "LSTM-DRL below FA-DRL in AoI and power at every setting", "yes",
          fig9(lambda _: [Less(m, setting(LSTM, z), setting(FA, z)) for z in FIG9_GRID
                          for m in ("ergodic_age", "ergodic_power_w")], predictors=(LSTM,)),
          why="the LSTM is no more accurate than the FA on Markov traffic (Table II)"),
    Claim("table3.reward_rises", "Table III", "the reward rises over the training episodes",
          "−5 700 → −980, at every row", reward_rises),
)


def judge_all(summaries: dict) -> list[Row]:
    """Every claim of :data:`CLAIMS`, judged on ``summaries``."""
    return [Row(c, c.judge(summaries)) for c in CLAIMS]


def check_failures(rows: list[Row]) -> list[Row]:
    """The claims REPRODUCTION says hold that fail: a non-empty list fails ``--check``."""
    return [r for r in rows if r.breaks_the_check]
