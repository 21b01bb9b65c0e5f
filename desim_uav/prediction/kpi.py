"""Traffic-prediction KPIs of Sec. VI-A: MSE, confusion matrix, precision, recall, F1, accuracy."""

from __future__ import annotations

import numpy as np


def mse(true_prob, pred_prob) -> float:
    """MSE = mean over slots and devices of (Y_d - Y~_d)^2, against the true P(w_d(t) = 1 | S(t))."""
    return float(np.mean((np.asarray(true_prob) - np.asarray(pred_prob)) ** 2))


def mse_over_time(true_prob, pred_prob) -> np.ndarray:
    """(T,) (1/D) sum_d (Y_d(t) - Y~_d(t))^2, the curve of Fig. 4a."""
    return np.mean((np.asarray(true_prob) - np.asarray(pred_prob)) ** 2, axis=1)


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
