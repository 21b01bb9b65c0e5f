"""Traffic-prediction KPIs of Sec. VI-A: MSE, confusion matrix, precision, recall, F1, accuracy.

The paper scores the FA's probability Y~_d against "the true activation
probabilities Y_d" without saying at which state Y_d is evaluated. Both
readings are computed (docs/MODEL.md#mse-reference):

``mse_vs_current_state``
    against P(w_d(t) = 1 | S(t)), eq. (activation_Prop) at the true S(t). No
    predictor that sees only W(0..t-1) can foresee the event flips of slot t,
    so this has a floor of about sum_k eps_k (Delta q)^2.
``mse_vs_previous_state``
    against P(w_d(t) = 1 | S(t-1)), eq. (activation_t_1) at the true S(t-1):
    the same formula the FA evaluates at its S*(t-1), so this measures only the
    error of the state estimate, and has no floor. Row 0 has no S(-1) and is
    not scored (NaN in the per-slot curve).
"""

from __future__ import annotations

import numpy as np

from desim_uav.model.traffic import activation_probability, next_activation_probability


def truth_given_current_state(S, activation) -> np.ndarray:
    """(T, D) P(w_d(t) = 1 | S(t)) along the true event path ``S`` (T, K)."""
    return activation_probability(S, activation)


def truth_given_previous_state(S, activation, eps_on, eps_off) -> np.ndarray:
    """(T, D) P(w_d(t) = 1 | S(t-1)) along the true event path; row 0 is NaN (no S(-1))."""
    S = np.asarray(S)
    out = np.full((S.shape[0], np.asarray(activation).shape[0]), np.nan)
    out[1:] = next_activation_probability(S[:-1], activation, eps_on, eps_off)
    return out


def mse(true_prob, pred_prob) -> float:
    """Mean over slots and devices of (Y_d - Y~_d)^2; rows where the truth is NaN are skipped."""
    err = (np.asarray(true_prob, dtype=float) - np.asarray(pred_prob, dtype=float)) ** 2
    return float(np.nanmean(err)) if np.isfinite(err).any() else float("nan")


def mse_over_time(true_prob, pred_prob) -> np.ndarray:
    """(T,) (1/D) sum_d (Y_d(t) - Y~_d(t))^2, the curve of Fig. 4a (NaN where the truth is)."""
    return np.mean((np.asarray(true_prob, dtype=float) - np.asarray(pred_prob, dtype=float)) ** 2, axis=1)


def truths(S, activation, eps_on, eps_off) -> dict[str, np.ndarray]:
    """Both readings' true activation probabilities along the event path, keyed by what they compare."""
    return {
        "vs_current_state": truth_given_current_state(S, activation),
        "vs_previous_state": truth_given_previous_state(S, activation, eps_on, eps_off),
    }


def both_mse(S, activation, eps_on, eps_off, prob, rows=slice(None)) -> dict[str, float]:
    """``{"mse_vs_current_state": ..., "mse_vs_previous_state": ...}`` of ``prob`` on ``rows``."""
    prob = np.asarray(prob, dtype=float)
    return {f"mse_{k}": mse(v[rows], prob[rows]) for k, v in truths(S, activation, eps_on, eps_off).items()}


def classification(w, decision) -> dict:
    """Confusion matrix and per-class scores of binary decisions against the activity.

    ``confusion`` is laid out as in the paper's Table II: rows are the actual
    class (active, silent), columns the predicted class (active, silent).
    """
    w = np.asarray(w).astype(bool).ravel()
    y = np.asarray(decision).astype(bool).ravel()
    tp = int(np.sum(w & y))
    fn = int(np.sum(w & ~y))
    fp = int(np.sum(~w & y))
    tn = int(np.sum(~w & ~y))

    def scores(tp_, fp_, fn_):
        prec = tp_ / (tp_ + fp_) if tp_ + fp_ else 0.0
        rec = tp_ / (tp_ + fn_) if tp_ + fn_ else 0.0
        f1 = 2 * prec * rec / (prec + rec) if prec + rec else 0.0
        return {"precision": prec, "recall": rec, "f1": f1}

    n = tp + fn + fp + tn
    return {
        "accuracy": (tp + tn) / n if n else 0.0,
        "active": scores(tp, fp, fn),
        "silent": scores(tn, fn, fp),
        "confusion": [[tp, fn], [fp, tn]],
        "confusion_layout": "rows actual (active, silent), columns predicted (active, silent)",
        "counts": {"tp": tp, "fn": fn, "fp": fp, "tn": tn},
    }
