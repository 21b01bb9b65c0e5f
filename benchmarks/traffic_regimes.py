"""The traffic predictors across traffic regimes: ``python benchmarks/traffic_regimes.py [--quick] [--out R.json]``.

For each regime and seed one trace of ``--slots`` slots (default 10 000) is
drawn from the regime's traffic model with
:func:`desim_uav.prediction.synthetic.sample_activity` (as
``paper_figures/predictor_probe.py`` does, holding-time law included); FA,
the Bayesian filter and the LSTM predict every slot and are scored on the rows
from ``--train-slots`` on (default 5 000: what ``desim-uav predict --trace T
--predictor lstm`` does): accuracy of the 0.5-threshold decision, and both MSE
readings of :func:`desim_uav.prediction.kpi.both_mse` (against P(w|S(t)) and
against P(w|S(t-1))). The LSTM trains on the rows before ``--train-slots``, or
with ``--lstm-train-slots N`` on N slots of an independent trace (seed + 1000),
which is what a simulation's ``LstmPredictor`` does (``observation.lstm_train_slots``
= 10 000). The filters know the regime's true eps and p_dk; under a non-geometric
holding law (``paper-deterministic``, ``paper-lognormal``) "bayes" is the
Markov filter, no longer the exact one. Under ``paper-deterministic`` the
three events share one period (16 + 25 slots), so their relative phases are
fixed for a whole trace: an LSTM trained on the trace's own first half learns
them and beats the Markov filter, one trained on an independent trace
(``--lstm-train-slots``) learns the wrong ones and falls far behind it.
``deterministic-drifting`` (``scenarios/paper_deterministic.toml``) gives the
events distinct cycles (41, 36, 45 slots), so the phases drift and an LSTM
trained on an independent trace meets them all.

Regimes: ``paper-slow``, ``paper``, ``bursty``, ``memoryless``, ``noisy_fast``
(``scenarios/noisy_fast.toml``), ``paper-deterministic`` and ``paper-lognormal``
(``paper`` with ``events.holding`` overridden), and on request ``dense``
(D = 100). Seconds: FA and Bayes, filtering the whole trace; LSTM, training
plus predicting (torch on one thread), with its stopping epoch and the best
(kept) epoch. Prints a Markdown table of the means over seeds, with the LSTM's
gap to the Bayesian filter (mean and worst seed); ``--out`` writes every run
and the summary as JSON. No number here is asserted anywhere.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

#: label -> (scenario source, dotted overrides)
REGIMES: dict[str, tuple[str, dict]] = {
    "paper-slow": ("paper-slow", {}),
    "paper": ("paper", {}),
    "bursty": ("bursty", {}),
    "memoryless": ("memoryless", {}),
    "noisy_fast": (str(ROOT / "scenarios" / "noisy_fast.toml"), {}),
    "paper-deterministic": ("paper", {"events.holding": "deterministic"}),
    "paper-lognormal": ("paper", {"events.holding": "lognormal"}),
    "deterministic-drifting": (str(ROOT / "scenarios" / "paper_deterministic.toml"), {}),
    "dense": ("dense", {}),
}
DEFAULT_REGIMES = [r for r in REGIMES if r != "dense"]
PREDICTORS = ("fa", "bayes", "lstm")


def load_regime(label: str):
    from desim_uav.scenario import load_scenario

    source, overrides = REGIMES[label]
    return load_scenario(source).override(overrides)


def draw(sc, world, slots: int, seed: int):
    from desim_uav.prediction.synthetic import sample_activity

    ev = sc.events
    return sample_activity(world.eps_on, world.eps_off, world.activation, slots, seed,
                           holding=ev.holding, holding_cv=ev.holding_cv)


def run_one(label: str, seed: int, args) -> list[dict]:
    """Every predictor on the trace of (regime, seed): one record each."""
    from desim_uav.prediction.forward import predict
    from desim_uav.prediction.joint import JointChain
    from desim_uav.prediction.kpi import both_mse, classification
    from desim_uav.prediction.lstm import LstmConfig, LstmModel
    from desim_uav.world import build_world

    sc = load_regime(label)
    world = build_world(sc)
    w, s = draw(sc, world, args.slots, seed)
    n = args.train_slots
    held = slice(n, w.shape[0])
    out = []
    for name in args.predictors:
        rec: dict = {"regime": label, "seed": seed, "predictor": name, "devices": int(w.shape[1]),
                     "slots": int(w.shape[0]), "scored_from": n}
        t0 = time.perf_counter()
        if name == "lstm":
            train = w[:n] if args.lstm_train_slots is None else draw(sc, world, args.lstm_train_slots, seed + 1000)[0]
            model = LstmModel(w.shape[1], LstmConfig(seed=args.lstm_seed))
            rep = model.fit(train)
            prob = model.predict(w)
            rec.update(train_slots=rep.train_slots, train_seconds=rep.seconds, epochs=len(rep.val_loss),
                       best_epoch=rep.best_epoch + 1, stopped_early=rep.stopped_early,
                       best_val_loss=rep.val_loss[rep.best_epoch])
        else:
            chain = JointChain.from_params(world.eps_on, world.eps_off, world.activation)
            prob = predict(chain, w, name)
        rec["seconds"] = time.perf_counter() - t0
        rec.update(both_mse(s, world.activation, world.eps_on, world.eps_off, prob, held))
        rec.update(classification(w[held], (prob[held] > 0.5).astype(np.int8)))
        out.append(rec)
    return out


def summarise(records: list[dict]) -> list[dict]:
    """Means over seeds per (regime, predictor), with the gap to bayes on the same traces."""
    exact = {(r["regime"], r["seed"]): r["accuracy"] for r in records if r["predictor"] == "bayes"}
    rows = []
    for key in dict.fromkeys((r["regime"], r["predictor"]) for r in records):
        rs = [r for r in records if (r["regime"], r["predictor"]) == key]
        row = {"regime": key[0], "predictor": key[1], "seeds": len(rs),
               "accuracy": float(np.mean([r["accuracy"] for r in rs])),
               "mse_vs_current_state": float(np.mean([r["mse_vs_current_state"] for r in rs])),
               "mse_vs_previous_state": float(np.mean([r["mse_vs_previous_state"] for r in rs])),
               "seconds": float(np.mean([r["seconds"] for r in rs]))}
        gaps = [100 * (exact[(r["regime"], r["seed"])] - r["accuracy"]) for r in rs
                if (r["regime"], r["seed"]) in exact]
        if gaps:
            row.update(gap_pp_mean=float(np.mean(gaps)), gap_pp_worst=float(np.max(gaps)))
        if key[1] == "lstm":
            row.update(epochs=[r["epochs"] for r in rs], best_epochs=[r["best_epoch"] for r in rs],
                       stopped_early=all(r["stopped_early"] for r in rs),
                       seconds_max=float(np.max([r["seconds"] for r in rs])))
        rows.append(row)
    return rows


def table(rows: list[dict], n_train: int) -> str:
    lines = [
        "| regime | predictor | accuracy % | gap to bayes, pp (mean / worst) | MSE vs P(w|S(t)) "
        "| MSE vs P(w|S(t-1)) | seconds | LSTM epochs: stop / best |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for r in rows:
        gap = f"{r['gap_pp_mean']:+.2f} / {r['gap_pp_worst']:+.2f}" if "gap_pp_mean" in r else ""
        ep = ", ".join(f"{a}/{b}" for a, b in zip(r["epochs"], r["best_epochs"], strict=True)) if "epochs" in r else ""
        if "epochs" in r and not r["stopped_early"]:
            ep += " (cap!)"
        secs = f"{r['seconds']:.3f}" if r["seconds"] < 1 else f"{r['seconds']:.1f} (max {r['seconds_max']:.1f})"
        lines.append(f"| {r['regime']} | {r['predictor']} | {100 * r['accuracy']:.2f} | {gap} "
                     f"| {r['mse_vs_current_state']:.4f} | {r['mse_vs_previous_state']:.4f} | {secs} | {ep} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="e.g. `--quick` (one seed, ~2 min on 2 cores); `--lstm-train-slots 10000` for the simulations' setting",
    )
    ap.add_argument("--regimes", default=",".join(DEFAULT_REGIMES),
                    help=f"comma-separated, from {', '.join(REGIMES)} (default: all but dense)")
    ap.add_argument("--predictors", default=",".join(PREDICTORS), help="comma-separated, from fa, bayes, lstm")
    ap.add_argument("--seeds", type=int, default=3, help="trace seeds 0..N-1 per regime (default 3)")
    ap.add_argument("--quick", action="store_true", help="one seed")
    ap.add_argument("--slots", type=int, default=10_000, help="slots per trace (default 10 000)")
    ap.add_argument("--train-slots", type=int, default=5_000,
                    help="rows the LSTM trains on; every predictor is scored on the rest (default 5 000)")
    ap.add_argument("--lstm-train-slots", type=int, default=None, metavar="N",
                    help="train the LSTM on N slots of an independent trace instead (simulations: 10 000)")
    ap.add_argument("--lstm-seed", type=int, default=0, help="seed of the LSTM's weights and windows")
    ap.add_argument("--out", "-o", help="write every run and the summary to this JSON file")
    args = ap.parse_args(argv)
    regimes = [r for r in args.regimes.split(",") if r]
    unknown = [r for r in regimes if r not in REGIMES]
    args.predictors = [p for p in args.predictors.split(",") if p]
    bad = [p for p in args.predictors if p not in PREDICTORS]
    if unknown or bad:
        ap.error(f"unknown regime(s) {unknown} or predictor(s) {bad}; choose from {list(REGIMES)} and {list(PREDICTORS)}")
    if not 0 < args.train_slots < args.slots:
        ap.error("--train-slots must lie between 0 and --slots")
    seeds = range(1 if args.quick else args.seeds)

    import torch

    torch.set_num_threads(1)
    records: list[dict] = []
    for label in regimes:
        try:
            load_regime(label)
        except Exception as exc:  # e.g. events.holding unknown to this version of the schema
            print(f"skipping {label}: {exc}")
            continue
        for seed in seeds:
            recs = run_one(label, seed, args)
            records += recs
            print("  " + "  ".join(f"{label} s{seed} {r['predictor']} {100 * r['accuracy']:.2f}% "
                                   f"{r['seconds']:.1f}s" for r in recs), flush=True)
    rows = summarise(records)
    lstm_train = (f"the first {args.train_slots} rows" if args.lstm_train_slots is None
                  else f"{args.lstm_train_slots} slots of an independent trace")
    print(f"\n{args.slots}-slot traces, seeds {list(seeds)}, scored on rows {args.train_slots}..; "
          f"LSTM trained on {lstm_train}\n")
    print(table(rows, args.train_slots))
    if args.out:
        payload = {"slots": args.slots, "train_slots": args.train_slots, "lstm_train_slots": args.lstm_train_slots,
                   "seeds": list(seeds), "summary": rows, "runs": records}
        Path(args.out).write_text(json.dumps(payload, indent=2))
        print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
