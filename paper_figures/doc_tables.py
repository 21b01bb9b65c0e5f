"""The Markdown blocks docs/REPRODUCTION.md and README.md show, rendered from a run's summaries.

:func:`blocks` maps each marker name (``<!-- report:NAME begin -->`` ...
``<!-- report:NAME end -->`` in the documents) to its text; every number in
them comes from the summaries ``{"fig8": <fig8_summary.json>, ...,
"timings": <timings.json>}`` of :func:`paper_figures.report.load`.
"""

from __future__ import annotations

from datetime import UTC, datetime

from paper_figures import timings
from paper_figures.claims import (
    FAILS,
    HOLDS,
    NA,
    check_failures,
    judge_all,
    num,
    pct,
    per100,
    show_confusion,
)

#: Table II's regimes in the order the documents show them (table2.REGIMES' labels)
REGIME_ORDER = ("slow events (paper-slow)", "paper", "paper, BS sees served devices only",
                "paper, deterministic holding")
REGIME_NAMES = {"slow events (paper-slow)": "`paper-slow`", "paper": "`paper`",
                "paper, BS sees served devices only": "`paper`, BS sees served devices only",
                "paper, deterministic holding": "deterministic holding (`scenarios/paper_deterministic.toml`)"}
SLOW = "slow events (paper-slow)"
FIG8_ORDER = ("RW", "TDMA", "greedy-AoI (FA)", "greedy-genie", "FA-DRL", "LSTM-DRL", "genie-DRL", "Bayes-DRL")
PAPER_TABLE3 = (1, 2000, 4000, 6000, 8000, 10000)
PAPER_TABLE3_REWARD = (-5700, -4145, -1950, -1660, -1090, -980)


def cell(text: object) -> str:
    return str(text).replace("|", "\\|")


def table(header: list[str], rows: list[list[object]]) -> str:
    lines = ["| " + " | ".join(map(cell, header)) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(map(cell, row)) + " |" for row in rows]
    return "\n".join(lines)


def bold(text: str, on: bool = True) -> str:
    return f"**{text}**" if on else text


def signed(x: float, digits: int = 2) -> str:
    return ("+" if x > 0 else "") + num(x, digits)


def seconds(x: float | None, digits: int = 2) -> str:
    return "—" if x is None else f"{x:.{digits}g} s"


# --- wall time ----------------------------------------------------------------------------------------------

def walltime(s: dict) -> str:
    t = s.get("timings")
    if not t:
        return "The run's wall time was not recorded (no `timings.json`)."
    wall, procs, sittings = timings.wall_time(t)
    profile = sorted({e.get("profile", "?") for e in t.values()})
    day = datetime.fromtimestamp(min(e["started"] for e in t.values()), UTC).strftime("%Y-%m-%d")
    parts = [f"`--only {','.join(names)}` ({num(sec, 0)} s)" for names, sec in procs]
    cpus = sorted({e.get("cpus") for e in t.values() if e.get("cpus")})
    on = f" on {cpus[0]} CPU cores" if len(cpus) == 1 else ""
    if sittings > 1:
        return (f"The `{', '.join(profile)}` summaries come from {sittings} sittings{on}; "
                f"their scripts' wall times add up to {num(wall, 0)} s: " + ", ".join(parts) + ".")
    how = "one process" if len(procs) == 1 else f"{len(procs)} processes side by side: " + " beside ".join(parts)
    return (f"Measured wall time of the `{', '.join(profile)}` run these numbers come from, as `timings.json` "
            f"records its last sitting ({day}{on}): **{num(wall, 0)} s** ({wall / 60:.0f} min) for the whole set, "
            f"as {how}; agents and evaluations already in the output folder are read, not recomputed.")


# --- traffic prediction (Fig. 4a, Table II) ------------------------------------------------------------

def _probe_text(kp: dict) -> dict[str, str]:
    fa, bayes, lstm = kp["fa"], kp["bayes"], kp["lstm"]
    d = fa["devices"]
    return {
        "mse": (f"{pct(fa['mse_vs_previous_state'], 3)} vs P(w | S(t−1)) (exact filter "
                f"{pct(bayes['mse_vs_previous_state'], 3)}, LSTM {pct(lstm['mse_vs_previous_state'], 3)}); "
                f"{pct(fa['mse_vs_current_state'])} vs P(w | S(t))"),
        "mse_short": (f"{pct(fa['mse_vs_previous_state'], 3)} / {pct(fa['mse_vs_current_state'], 3)} (exact filter "
                      f"{pct(bayes['mse_vs_previous_state'], 3)} / {pct(bayes['mse_vs_current_state'], 3)}, LSTM "
                      f"{pct(lstm['mse_vs_previous_state'], 3)} / {pct(lstm['mse_vs_current_state'], 3)})"),
        "epochs": f"{lstm.get('epochs', '—')} epochs",
        "active": pct(per100(lstm["confusion"])[0].sum() / 100, 1),
        "accuracy": f"{pct(lstm['accuracy'])} (FA {pct(fa['accuracy'])}, exact filter {pct(bayes['accuracy'])})",
        "confusion": show_confusion(lstm["confusion"]),
        "pr": f"{pct(lstm['active']['precision'], 1)} / {pct(lstm['active']['recall'], 1)}",
        "lstm_time": f"LSTM {num(lstm['train_seconds'], 1)} s for all {d}",
    }


def prediction(s: dict) -> str:
    f4a, t2 = s.get("fig4a"), s.get("table2")
    if not f4a or not t2:
        return "(no fig4a or table2 summary in the run)"
    kp = t2["probes"]
    fa, lstm = kp["fa"], kp["lstm"]
    ours = _probe_text(kp)
    slow_kp = t2.get("regimes", {}).get(SLOW)
    slow = _probe_text(slow_kp) if slow_kp else {}
    det = next((v for k, v in t2.get("regimes", {}).items() if "deterministic" in k), None)
    slot, last = f4a["claim_slot"], f4a["slots"] - 1
    prev = {d: f4a[f"D={d}"]["vs S(t-1)"] for d in (10, 7)}
    now = {d: f4a[f"D={d}"]["vs S(t)"] for d in (10, 7)}
    first = sorted({prev[d]["first_slot_staying_below"] for d in (10, 7)}, key=lambda x: (x is None, x))
    fig4a_ours = (f"vs P(w | S(t−1)): {pct(prev[10]['mean_mse_from_claim_slot'])} (D = 10) and "
                  f"{pct(prev[7]['mean_mse_from_claim_slot'])} (D = 7) over slots {slot}–{last}, below 0.5 % from "
                  f"slot {' / '.join(map(str, first))} on; vs P(w | S(t)): {pct(now[10]['mean_mse_from_claim_slot'], 1)} "
                  f"(D = 10) and {pct(now[7]['mean_mse_from_claim_slot'], 1)} (D = 7) over slots {slot}–{last}, falling "
                  f"from {pct(now[10]['mse_first_scored_slot'], 0)} at slot 0")
    ep = f4a.get("lstm", {})
    train_slots = lstm.get("train_slots")
    lstm_ours = (f"early stopping after {ep.get('epochs')} epochs, best {ep.get('best_epoch')} (validation BCE "
                 f"{ep.get('best_val_loss', float('nan')):.3f}, {num(f4a.get('lstm_train_slots', train_slots), 0)} "
                 "training slots)")
    d = fa["devices"]
    horizon, n_test = t2.get("horizon"), t2.get("dqn_test_episodes")
    test = t2.get("dqn_test_seconds", {})
    names = {"fa": "FA-DRL", "lstm": "LSTM-DRL", "bayes": "Bayes-DRL"}
    dqn = ", ".join(f"{names[p]} {seconds(test.get(p), 2)}" for p in ("fa", "lstm", "bayes") if test.get(p) is not None)
    if horizon:
        dqn += f" ({horizon}-slot episodes, median of {n_test})"
    mem = (f"FA {fa['peak_rss_mb']:.0f} MB, LSTM {lstm['peak_rss_mb']:.0f} MB — peak RSS of a child process running "
           f"only that predictor, **for all {d} devices**; {fa['peak_rss_mb'] - fa['peak_rss_after_imports_mb']:.0f} MB "
           f"and {lstm['peak_rss_mb'] - lstm['peak_rss_after_imports_mb']:.0f} MB above the process's imports")
    timing = (f"FA {fa['predict_seconds'] / d:.2g} s (the forward pass over {num(fa['slots'], 0)} slots; it needs no "
              f"training with the model known), LSTM {lstm['train_seconds'] / d:.2g} s "
              f"({num(lstm['train_seconds'], 1)} s for all {d} devices: one network serves them all)")
    better = f"not on Markov traffic: {pct(lstm['accuracy'])} against the FA's {pct(fa['accuracy'])}"
    if det:
        better += (f"; **yes with deterministic periods** (`scenarios/paper_deterministic.toml`): LSTM "
                   f"{pct(det['lstm']['accuracy'])} against the FA's {pct(det['fa']['accuracy'])}")
    slow_better = (f"{pct(slow_kp['lstm']['accuracy'])} against {pct(slow_kp['fa']['accuracy'])}" if slow_kp else "—")
    rows = [
        ["FA MSE \"after 12 time slots decreases to less than 0.5 %\" (Fig. 4a)", "< 0.5 %", fig4a_ours,
         "— (*command*, below)"],
        ["FA average MSE (Table II)", "0.16 %", ours["mse"], slow.get("mse_short", "—")],
        ["LSTM loss \"converges after about 20 epochs\" (Fig. 4a)", "≈ 20 epochs", lstm_ours,
         f"{slow['epochs']} (Table II regimes)" if slow else "—"],
        ["share of active instants", "48 + 2 of 100", ours["active"], slow.get("active", "—")],
        ["LSTM accuracy (Table II)", "94 %", bold(pct(lstm["accuracy"])) + ours["accuracy"][len(pct(lstm["accuracy"])):],
         slow.get("accuracy", "—")],
        ["LSTM confusion per 100 instants, rows actual (active, silent), columns predicted", "(48 2; 4 46)",
         bold(ours["confusion"]), slow.get("confusion", "—")],
        ["LSTM precision / recall, active", "92 % / 96 %", ours["pr"], slow.get("pr", "—")],
        ["training time per device (Table II)", "FA 6 s, LSTM 150 s", timing, slow.get("lstm_time", "—")],
        ["DQN time per test episode (Table II)", "FA-DRL 0.015 s, LSTM-DRL 0.2 s", dqn or "—", "—"],
        ["memory per device (Table II)", "FA 190 MB, LSTM 1 200 MB", mem, "—"],
        ["\"LSTM predicts better than the FA\"", "yes", better, slow_better],
    ]
    return table(["claim or number", "paper", "`paper` (ours)", "`paper-slow` (ours)"], rows)


def regimes(s: dict) -> str:
    t2 = s.get("table2")
    if not t2 or not t2.get("regimes"):
        return "(no Table II regimes in the run)"
    reg = t2["regimes"]
    order = [k for k in REGIME_ORDER if k in reg] + sorted(k for k in reg if k not in REGIME_ORDER)
    rows = []
    for k in order:
        v = reg[k]
        fa, bayes, lstm = (v[p]["accuracy"] for p in ("fa", "bayes", "lstm"))
        note = f"MSEs (FA) {pct(v['fa']['mse_vs_previous_state'], 3)} / {pct(v['fa']['mse_vs_current_state'])}"
        if "deterministic" in k:
            lstm_now, fa_now = v["lstm"]["mse_vs_current_state"], v["fa"]["mse_vs_current_state"]
            note = (f"the LSTM's MSE vs P(w | S(t)) is {pct(lstm_now, 3)} against the FA's {pct(fa_now)}"
                    + (": it foresees the flips" if lstm_now < fa_now else ""))
        rows.append([REGIME_NAMES.get(k, k), pct(fa), pct(bayes) + (" (Markov)" if "deterministic" in k else ""),
                     bold(pct(lstm), abs(lstm - fa) > 0.01), note])
    return table(["regime", "FA", "exact filter", "LSTM", "note"], rows)


# --- Fig. 8 ---------------------------------------------------------------------------------------------

def fig8(s: dict) -> str:
    f8 = s.get("fig8")
    if not f8:
        return "(no fig8 summary in the run)"
    pol = f8["policies"]
    names = [n for n in FIG8_ORDER if n in pol] + [n for n in pol if n not in FIG8_ORDER]
    best_age = min(pol[n]["ergodic_age"]["mean"] for n in names)
    best_reward = max(pol[n]["mean_reward"]["mean"] for n in names)
    rows = []
    for n in names:
        v = pol[n]
        a = v["ergodic_age"]
        d = a.get("minus_rw")
        delta = f"{signed(d['mean'])} [{signed(d['low'])}, {signed(d['high'])}]" if d else "—"
        rows.append([n, bold(f"{num(a['mean'])} ± {num(a['ci95']['half_width'])}", a["mean"] == best_age), delta,
                     num(v["accumulative_regret"]["mean"], 0), num(1e9 * v["ergodic_power_w"]["mean"], 3),
                     bold(num(v["mean_reward"]["mean"]), v["mean_reward"]["mean"] == best_reward)])
    header = ["policy", "ergodic AoI A_e", "ΔA_e vs RW [95 % CI]", f"accumulative regret R_c({f8['slots']})",
              "ergodic power P_e (nW)", "mean reward r(t)"]
    return table(header, rows) + "\n\n" + fig8_ratios(s)


def _ratio(pol: dict, a: str, b: str, metric: str) -> str:
    return f"{pol[a][metric]['mean'] / pol[b][metric]['mean']:.2f}x"


def fig8_ratios(s: dict) -> str:
    pol = s["fig8"]["policies"]
    drl = [n for n in ("FA-DRL", "LSTM-DRL") if n in pol]
    if "RW" not in pol or not drl:
        return ""
    each = " and ".join
    line = (f"Against RW, {each(drl)}: AoI {each(_ratio(pol, n, 'RW', 'ergodic_age') for n in drl)}, regret "
            f"{each(_ratio(pol, n, 'RW', 'accumulative_regret') for n in drl)}, power "
            f"{each(_ratio(pol, n, 'RW', 'ergodic_power_w') for n in drl)}")
    if "genie-DRL" in pol:
        line += (f"; against genie-DRL's AoI ({num(pol['genie-DRL']['ergodic_age']['mean'])}): "
                 f"{each(_ratio(pol, n, 'genie-DRL', 'ergodic_age') for n in drl)}")
    return line + "."


# --- Table III, Fig. 9, Fig. 4b -----------------------------------------------------------------------------

def table3(s: dict) -> str:
    t3 = s.get("table3")
    if not t3:
        return "(no table3 summary in the run)"
    marks, rewards = t3["checkpoints"], t3["rewards"]
    agents = [a for a in ("FA-DRL", "LSTM-DRL", "genie-DRL", "Bayes-DRL") if a in rewards]
    agents += [a for a in rewards if a not in agents]
    same = len(marks) == len(PAPER_TABLE3)
    rows = []
    for i, e in enumerate(marks):
        label = str(e) if i == 0 or not same else f"{e} ({'paper: ' if i == 1 else ''}{num(PAPER_TABLE3[i], 0)})"
        rows.append([label, num(PAPER_TABLE3_REWARD[i], 0) if same else "—", *(num(rewards[a][i], 0) for a in agents)])
    ratios = [rewards[a][0] / rewards[a][-1] for a in agents if rewards[a][-1]]
    paper = PAPER_TABLE3_REWARD[0] / PAPER_TABLE3_REWARD[-1]
    line = (f"From episode 1 to episode {marks[-1]} the reward rises {min(ratios):.1f}–{max(ratios):.1f}x "
            f"(the paper's, over 10 000 episodes: {paper:.1f}x); {t3['episodes']} episodes per agent.")
    return table(["episode", "paper (LSTM-DRL)", *agents], rows) + "\n\n" + line


def fig9(s: dict) -> str:
    f9 = s.get("fig9")
    if not f9:
        return "(no fig9 summary in the run)"
    pts = f9["points"]
    labels = [lab for lab in ("FA-DRL", "LSTM-DRL") if any(k.startswith(lab + " (") for k in pts)]
    grid = [tuple(z) for z in f9["settings"]]
    cols = [("ergodic_age", "A_e", 1.0, 2, True), ("ergodic_power_w", "P_e (nW)", 1e9, 3, False),
            ("accumulative_regret", "R_c", 1.0, 0, False)]
    best = {(m, lab): min(pts[f"{lab} ({z[0]:g}, {z[1]:g})"][m]["mean"] for z in grid) for m, *_ in cols for lab in labels}
    rows = []
    for z in grid:
        row = [f"({z[0]:g}, {z[1]:g})"]
        for m, _, scale, digits, ci in cols:
            for lab in labels:
                v = pts[f"{lab} ({z[0]:g}, {z[1]:g})"][m]
                text = num(scale * v["mean"], digits)
                if ci:
                    text += f" ± {num(scale * v['ci95']['half_width'], digits)}"
                row.append(bold(text, v["mean"] == best[(m, lab)]))
        rows.append(row)
    rw = f9.get("rw")
    if rw:
        row = ["RW (reference)"]
        for m, _, scale, digits, ci in cols:
            text = num(scale * rw[m]["mean"], digits) + (f" ± {num(scale * rw[m]['ci95']['half_width'], digits)}" if ci else "")
            row += [text] + [""] * (len(labels) - 1)
        rows.append(row)
    header = ["(ζ1, ζ2)"] + [f"{lab} {name}" for _, name, *_ in cols for lab in labels]
    eff = f9.get("pareto_efficient", [])
    line = (f"Pareto efficient in (A_e, P_e, R_c) together (filled in Fig. 9c): {', '.join(eff)}; "
            f"{f9['replications']} replications × {num(f9['slots'], 0)} slots per point.")
    return table(header, rows) + "\n\n" + line


def fig4b(s: dict) -> str:
    f4b = s.get("fig4b")
    if not f4b:
        return "(no fig4b summary in the run)"
    rows = [[k, ", ".join(pct(x, 0) for x in v["lower_half_share_per_uav"]),
             pct(v["share_of_services_to_lower_devices"], 1) if v["share_of_services_to_lower_devices"] is not None
             else "—", num(v["mean_aoi"], 1)] for k, v in f4b["policies"].items()]
    return table(["policy", "slots in the lower half (UAV 1, UAV 2)", "services to the lower devices", "mean AoI"],
                 rows) + f"\n\nOne {f4b['slots']}-slot episode (seed {f4b['seed']}); the lower half is 5/11 of the grid."


# --- the verdicts, and the README's paragraph -----------------------------------------------------------------

def claims(s: dict) -> str:
    rows = judge_all(s)
    body = []
    for r in rows:
        v = r.verdict
        word = bold(v.verdict) if v.verdict != NA else v.verdict
        expected = "holds" if r.claim.expected else f"does not hold: {r.claim.why}"
        if not r.claim.expected and v.verdict == HOLDS:
            expected += " (**it holds on this run**)"
        body.append([r.claim.figure, r.claim.text, r.claim.paper, v.ours, f"{word}: {v.reason}", expected])
    return table(["figure", "claim", "paper", "ours", "verdict", "expected"], body) + "\n\n" + tally(rows)


def tally(rows) -> str:
    n = {k: sum(r.verdict.verdict == k for r in rows) for k in (HOLDS, FAILS, NA)}
    expected = [r for r in rows if r.claim.expected]
    held = sum(r.verdict.verdict == HOLDS for r in expected)
    bad = check_failures(rows)
    tail = ("every one holds" if held == len(expected) else
            f"{held} hold" + (f", {len(bad)} fail ({', '.join(r.claim.key for r in bad)})" if bad else "")
            + (f", {len(expected) - held - len(bad)} n/a" if len(expected) - held - len(bad) else ""))
    return (f"{n[HOLDS]} of {len(rows)} claims hold, {n[FAILS]} fail, {n[NA]} n/a. Of the {len(expected)} "
            f"expected to hold (docs/REPRODUCTION.md), {tail}.")


def readme(s: dict) -> str:
    f4a, t2, f8 = s.get("fig4a"), s.get("table2"), s.get("fig8")
    if not (f4a and t2 and f8):
        return "(the run lacks fig4a, table2 or fig8)"
    rows = judge_all(s)
    kp = t2["probes"]
    det = next((v for k, v in t2.get("regimes", {}).items() if "deterministic" in k), None)
    prev = f4a["D=10"]["vs S(t-1)"]
    pol = f8["policies"]
    a = {n: num(pol[n]["ergodic_age"]["mean"]) for n in pol}
    regret = sorted(pol[n]["accumulative_regret"]["mean"] / pol["RW"]["accumulative_regret"]["mean"]
                    for n in ("FA-DRL", "LSTM-DRL"))
    power = [_ratio(pol, n, "RW", "ergodic_power_w") for n in ("FA-DRL", "LSTM-DRL")]
    text = (f"docs/REPRODUCTION.md puts each published number beside ours and judges each claim of the paper "
            f"(`desim-uav figures --check OUT`): on the committed {f8['profile']} run "
            f"{sum(r.verdict.verdict == HOLDS for r in rows)} of {len(rows)} hold. In short: LSTM accuracy "
            f"{pct(kp['lstm']['accuracy'], 1)} vs the paper's 94 %; FA MSE {pct(prev['mean_mse_from_claim_slot'])} against "
            f"P(w(t) | S(t−1)) after slot {f4a['claim_slot']}, below the 0.5 % line from slot "
            f"{prev['first_slot_staying_below']} on")
    if det:
        text += (f"; with deterministic event periods LSTM {pct(det['lstm']['accuracy'], 1)} against the FA's "
                 f"{pct(det['fa']['accuracy'], 1)}")
    text += (f". With the paper's ζ = ({f8['zeta'][0]:g}, {f8['zeta'][1]:g}) on `{f8['scenario']}` ({f8['profile']} "
             f"profile) FA-DRL and LSTM-DRL age {a['FA-DRL']} and {a['LSTM-DRL']} "
             f"({_ratio(pol, 'FA-DRL', 'RW', 'ergodic_age')} and {_ratio(pol, 'LSTM-DRL', 'RW', 'ergodic_age')} RW's "
             f"{a['RW']}), with {regret[0]:.2f}–{regret[1]:.2f}x RW's regret and {power[0]} and {power[1]} its power; "
             f"genie-DRL ages {a.get('genie-DRL', '—')}.")
    return text


#: marker name -> renderer
RENDERERS = {
    "walltime": walltime, "prediction": prediction, "table2-regimes": regimes, "fig8": fig8, "table3": table3,
    "fig9": fig9, "fig4b": fig4b, "claims": claims, "readme": readme,
}


def blocks(summaries: dict) -> dict[str, str]:
    """Every marker's text, rendered from ``summaries``."""
    return {name: render(summaries) for name, render in RENDERERS.items()}

