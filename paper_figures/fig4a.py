"""Fig. 4a: the FA's MSE over time for D = 7 and D = 10, and the LSTM's training and validation loss.

Left: MSE(t) = (1/D) sum_d (Y_d(t) - Y~_d(t))^2 between a true activation
probability Y_d(t) and the FA's prediction Y~_d(t) from W(0..t-1)
(eq. (activation_t_1)), averaged over ``fa_traces`` independent traces started
from the stationary law, with a 95% t-band, under both readings of "the true
activation probabilities" (docs/MODEL.md#mse-reference):

* solid, against P(w_d(t) = 1 | S(t-1)): eq. (activation_t_1) at the true
  S(t-1), the formula the FA evaluates at its estimate S*(t-1) (from t = 1;
  S(-1) does not exist);
* dashed, against P(w_d(t) = 1 | S(t)), eq. (activation_Prop): includes the
  flips of slot t, which no predictor can foresee (a floor).

The prior (the stationary marginal, what the FA predicts at t = 0) against
P(w | S(t)) is dotted, beside the paper's 0.5% line. The traffic is the
profile scenario's with D = 7 and D = 10 devices (its generator draws p_dk for
each).

Right: the per-slot binary cross-entropy of the LSTM (Sec. IV-B) on its
training and validation sequences per epoch, trained on ``lstm_train_slots``
slots of the D = 10 traffic (early stopping on the validation loss).

Writes fig4a.{png,pdf}, fig4a_mse.csv, fig4a_lstm.csv, fig4a_summary.json.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from desim_uav.prediction.forward import predict
from desim_uav.prediction.joint import JointChain
from desim_uav.prediction.kpi import mse_over_time, truths
from desim_uav.prediction.synthetic import sample_activity
from desim_uav.scenario import load_scenario
from desim_uav.world import build_world
from paper_figures import runner, style, writers
from paper_figures.plotting import band, figure, finish
from paper_figures.profiles import Profile
from paper_figures.runner import Progress

THRESHOLD = 0.005  # "after 12 time slots the MSE decreases to less than 0.5 %"
CLAIM_SLOT = 12


def traffic(profile: Profile, n_devices: int):
    """(eps_on, eps_off, p_dk) of the profile's scenario with ``n_devices`` devices."""
    world = build_world(load_scenario(profile.scenario).override({"devices.count": n_devices}))
    return world.eps_on, world.eps_off, world.activation


#: the two readings of the MSE: CSV/summary key, legend label, line style
READINGS = (("vs S(t-1)", "FA vs P(w(t) | S(t-1))", "-"), ("vs S(t)", "FA vs P(w(t) | S(t))", "--"))


def mse_curves(profile: Profile, n_devices: int, progress: Progress | None = None) -> dict[str, np.ndarray]:
    """(R, T) MSE curves over ``fa_traces`` traces of ``fa_trace_slots`` slots.

    Keys: the FA under each reading of :data:`READINGS` (column 0 of "vs S(t-1)" is NaN), and
    "prior vs S(t)", the stationary marginal against P(w(t) | S(t)).
    """
    eps_on, eps_off, p = traffic(profile, n_devices)
    chain = JointChain.from_params(eps_on, eps_off, p)
    prior = chain.init @ chain.q  # (D,) the stationary marginal
    out: dict[str, list] = {"vs S(t-1)": [], "vs S(t)": [], "prior vs S(t)": []}
    for r in range(profile.fa_traces):
        w, s = sample_activity(eps_on, eps_off, p, profile.fa_trace_slots, profile.eval_seed + r)
        truth = truths(s, p, eps_on, eps_off)
        now = truth["vs_current_state"]
        prob = predict(chain, w, "fa")
        out["vs S(t-1)"].append(mse_over_time(truth["vs_previous_state"], prob))
        out["vs S(t)"].append(mse_over_time(now, prob))
        out["prior vs S(t)"].append(mse_over_time(now, np.broadcast_to(prior, now.shape)))
        if progress and (r + 1) % 50 == 0:
            progress(f"fig4a: FA MSE, D = {n_devices}", r + 1, profile.fa_traces)
    return {k: np.array(v) for k, v in out.items()}


def claim_summary(mean: np.ndarray) -> dict:
    """How a mean MSE curve stands against the paper's "less than 0.5 % after 12 slots"."""
    tail = slice(min(CLAIM_SLOT, mean.size - 1), None)
    first = int(np.flatnonzero(np.isfinite(mean))[0])
    return {
        "first_scored_slot": first, "mse_first_scored_slot": float(mean[first]),
        "mse_at_claim_slot": float(mean[min(CLAIM_SLOT, mean.size - 1)]),
        "mean_mse_from_claim_slot": float(mean[tail].mean()),
        "share_of_slots_below_from_claim_slot": float(np.mean(mean[tail] < THRESHOLD)),
        "first_slot_staying_below": first_slot_below(mean, THRESHOLD),
    }


def first_slot_below(curve: np.ndarray, threshold: float) -> int | None:
    """The first slot t from which curve[t:] stays below ``threshold`` (None if never; NaN is not below)."""
    above = np.flatnonzero(~(curve < threshold))
    t = 0 if above.size == 0 else int(above[-1]) + 1
    return t if t < curve.size else None


def lstm_losses(profile: Profile, progress: Progress | None = None):
    from desim_uav.prediction.lstm import LstmConfig, LstmModel

    eps_on, eps_off, p = traffic(profile, 10)
    w, _ = sample_activity(eps_on, eps_off, p, profile.lstm_train_slots, profile.seed)
    model = LstmModel(w.shape[1], LstmConfig(seed=profile.seed, max_epochs=profile.lstm_max_epochs))
    cb = (lambda e, n: progress("fig4a: LSTM epochs", e, n)) if progress else None
    return model.fit(w, progress=cb)


def run(profile: Profile, out_dir: Path, progress: Progress | None = None) -> list[Path]:
    """Fig. 4a: FA MSE over time (D = 7, 10) and LSTM training/validation loss."""
    out_dir = Path(out_dir)
    fig, (ax, ax2) = figure(11.0, 4.2, ncols=2)
    t = np.arange(profile.fa_trace_slots)
    cols: dict[str, np.ndarray] = {"slot": t}
    summary: dict = {"profile": profile.name, "traces": profile.fa_traces, "slots": profile.fa_trace_slots,
                     "threshold": THRESHOLD, "claim_slot": CLAIM_SLOT}
    for d, color in ((7, "tab:blue"), (10, "tab:red")):
        curves = mse_curves(profile, d, progress)
        summary[f"D={d}"] = {}
        for key, label, ls in READINGS:
            rows = curves[key]
            scored = slice(1, None) if key == "vs S(t-1)" else slice(None)  # S(-1) does not exist
            mean = np.full(t.size, np.nan)
            half = np.full(t.size, np.nan)
            mean[scored], half[scored] = band(ax, t[scored], rows[:, scored], f"{label}, D = {d}", color, ls=ls,
                                              floor=1e-6)
            cols.update({f"fa {key} D={d}": mean, f"fa {key} D={d} lo": mean - half,
                         f"fa {key} D={d} hi": mean + half})
            summary[f"D={d}"][key] = claim_summary(mean)
        prior, _ = band(ax, t, curves["prior vs S(t)"], f"prior vs P(w(t) | S(t)), D = {d}", color, ls=":", floor=1e-6)
        cols[f"prior vs S(t) D={d}"] = prior
        summary[f"D={d}"]["prior_mse"] = float(prior.mean())
    ax.axhline(THRESHOLD, color="k", lw=0.8, ls="--", label="0.5 %")
    ax.set_yscale("log")
    ax.set_xlabel("time slot t (prediction from W(0..t-1))")
    ax.set_ylabel("MSE of the activation probability (log scale)")
    ax.set_title("FA prediction error", fontsize=10)

    rep = lstm_losses(profile, progress)
    ep = np.arange(1, len(rep.train_loss) + 1)
    ax2.plot(ep, rep.train_loss, "o-", ms=3, label="LSTM training loss")
    ax2.plot(ep, rep.val_loss, "s-", ms=3, label="LSTM validation loss")
    ax2.axvline(rep.best_epoch + 1, color="k", lw=0.8, ls=":", label=f"best epoch ({rep.best_epoch + 1})")
    ax2.set_xlabel("epoch")
    ax2.set_ylabel("binary cross-entropy per slot and device")
    ax2.set_title(f"LSTM (64, 128, 64), D = 10, {profile.lstm_train_slots} training slots", fontsize=10)
    summary["lstm"] = {"epochs": len(rep.train_loss), "best_epoch": rep.best_epoch + 1, "seconds": rep.seconds,
                       "final_train_loss": rep.train_loss[-1], "best_val_loss": min(rep.val_loss)}
    summary["lstm_train_slots"] = profile.lstm_train_slots
    cap = style.caption(profile, extra=f"{profile.fa_traces} traces x {profile.fa_trace_slots} slots of the "
                         f"{profile.scenario} traffic, seeds {profile.eval_seed}.., bands: 95% t-intervals", dqn=False)
    written = finish(fig, [ax, ax2], out_dir / "fig4a", "Fig. 4a: FA MSE over time and LSTM losses", cap)
    written.append(writers.write_csv(out_dir / "fig4a_mse.csv", cols))
    written.append(writers.write_csv(out_dir / "fig4a_lstm.csv", {"epoch": ep, "train_loss": rep.train_loss,
                                                                   "val_loss": rep.val_loss}))
    written.append(writers.write_json(out_dir / "fig4a_summary.json", summary))
    return written


if __name__ == "__main__":
    raise SystemExit(runner.script_main("fig4a", run))
