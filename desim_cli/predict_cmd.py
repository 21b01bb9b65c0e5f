"""``desim-uav predict``: predicted activation probabilities for every slot of a trace, and KPIs."""

from __future__ import annotations

import time

import numpy as np

from desim_cli.args import nonneg_int, positive_int
from desim_cli.paths import out_file
from desim_uav.errors import DesimError
from desim_uav.prediction import predictor_names
from desim_uav.resources import peak_rss_mb


def add_parser(sub) -> None:
    p = sub.add_parser(
        "predict",
        help="predict traffic on a trace with any predictor (fa, bayes, lstm, ...); write prob (T x D) and KPIs",
        description="Row t of `prob` is P(w_d(t) = 1 | W(0..t-1)); row 0 comes from the stationary "
        "law. KPIs are scored on the rows from --train-slots on (the LSTM, and --fit, learn from "
        "the rows before). The MSE is given under both readings of the paper's 'true activation "
        "probability': mse_vs_previous_state against P(w_d(t) = 1 | S(t-1)) (eq. activation_t_1 at "
        "the true S(t-1): the error of the state estimate alone) and mse_vs_current_state against "
        "P(w_d(t) = 1 | S(t)) (eq. activation_Prop: includes the flips of slot t no predictor can "
        "foresee). The output .npz holds both per-slot curves.",
    )
    p.add_argument("--trace", "-t", required=True, help="a trace .npz written by `desim-uav trace`")
    p.add_argument("--predictor", required=True, choices=predictor_names(),
                   help="the predictor: fa, bayes (the exact filter), lstm, stationary (the stationary law "
                   "P(w_d = 1) every slot: the blind yardstick) or genie (the truth W(t): the ceiling)")
    p.add_argument("--fit", action="store_true", help="estimate eps and p_dk by Baum-Welch instead of using the trace's")
    p.add_argument("--train-slots", type=positive_int, help="rows used for training/fitting (default: half the trace)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="seed (>= 0) of the LSTM's weights and batches, and of EM's starts")
    p.add_argument("--binary", action="store_true", help="store 0/1 decisions in prob (the paper's LSTM output)")
    p.add_argument("--out", "-o", required=True, help="output .npz with prob and decision")
    p.add_argument("--json", action="store_true", help="print the KPIs as JSON")
    p.add_argument("--no-progress", action="store_true", help="never draw a progress bar (the LSTM's epochs)")
    p.set_defaults(func=cmd_predict)


def cmd_predict(args) -> int:
    from desim_uav.prediction.joint import JointChain
    from desim_uav.prediction.kpi import classification, mse, mse_over_time, truths
    from desim_uav.recorder import atomic_savez, load_trace

    out = out_file(args.out, ".npz")
    tr = load_trace(args.trace, keys=("S", "W", "eps_on", "eps_off", "activation"))
    W = tr["W"].astype(np.int8)
    if W.ndim != 2:
        raise DesimError(f"{args.trace}: W has shape {W.shape}; expected T x D")
    T, D = W.shape
    eps_on, eps_off, act = tr["eps_on"], tr["eps_off"], tr["activation"]
    K = eps_on.size
    if act.shape != (D, K) or eps_off.shape != (K,) or tr["S"].shape != (T, K):
        raise DesimError(
            f"{args.trace}: shapes disagree: W is {W.shape}, S is {tr['S'].shape}, activation is "
            f"{act.shape}, eps_on has {eps_on.size} values; expected S (T, K), activation (D, K)"
        )
    if args.fit and args.predictor not in ("fa", "bayes"):
        raise DesimError(f"--fit estimates the FA's eps and p_dk, which {args.predictor} does not use: drop --fit "
                         "or use --predictor fa or bayes")
    n_train = args.train_slots if args.train_slots is not None else T // 2
    if not 0 < n_train < T:
        raise DesimError(f"--train-slots must be between 1 and {T - 1} for a {T}-slot trace, got {n_train}")

    info: dict = {"predictor": args.predictor, "slots": T, "devices": D, "events": K, "train_slots": n_train}
    t0 = time.perf_counter()
    extra: dict[str, np.ndarray] = {}
    if args.predictor in ("fa", "bayes"):
        from desim_uav.prediction.forward import predict

        chain = JointChain.from_params(eps_on, eps_off, act)
        if args.fit:
            from desim_uav.prediction.fit import baum_welch, match_events

            res = baum_welch(W[:n_train], K, seed=args.seed)
            fitted, perm = match_events(res.chain, chain)
            chain = fitted
            info["fit"] = {
                "loglik": res.loglik,
                "iterations": res.iterations,
                "converged": res.converged,
                "eps_on": fitted.eps_on.tolist(),
                "eps_off": fitted.eps_off.tolist(),
                "max_abs_error_activation": float(np.abs(fitted.activation - act).max()),
                "event_permutation": list(perm),
            }
            extra.update(fit_eps_on=fitted.eps_on, fit_eps_off=fitted.eps_off, fit_activation=fitted.activation)
        info["train_seconds"] = time.perf_counter() - t0 if args.fit else 0.0
        prob = predict(chain, W, args.predictor)
    elif args.predictor == "stationary":  # P(w_d = 1) = 1 - prod_k (1 - pi_k p_dk), pi_k = eps_on / (eps_on + eps_off)
        info["train_seconds"] = 0.0
        pi = eps_on / (eps_on + eps_off)
        prob = np.broadcast_to(1.0 - np.prod(1.0 - pi[None, :] * act, axis=1), (T, D)).copy()
    elif args.predictor == "genie":
        info["train_seconds"] = 0.0
        prob = W.astype(float)
    else:
        from desim_cli.progress import slot_progress
        from desim_uav.prediction.lstm import LstmConfig, LstmModel

        model = LstmModel(D, LstmConfig(seed=args.seed))
        with slot_progress(model.config.max_epochs, "lstm epochs", enabled=not args.no_progress) as cb:
            rep = model.fit(W[:n_train], progress=(lambda e, n: cb(e)) if cb else None)
        info["train_seconds"] = rep.seconds
        info["epochs"] = len(rep.train_loss)
        info["best_epoch"] = rep.best_epoch
        prob = model.predict(W)
        extra.update(train_loss=np.array(rep.train_loss), val_loss=np.array(rep.val_loss))
    info["predict_seconds"] = time.perf_counter() - t0 - info["train_seconds"]

    held = slice(n_train, T)
    decision = (prob > 0.5).astype(np.int8)
    truth = truths(tr["S"], act, eps_on, eps_off)  # both MSE readings (docs/MODEL.md#mse-reference)
    info.update({f"mse_{k}": mse(v[held], prob[held]) for k, v in truth.items()})
    info.update({f"mse_{k}_all_rows": mse(v, prob) for k, v in truth.items()})
    info.update(classification(W[held], decision[held]))
    info["peak_rss_mb"] = peak_rss_mb()
    out_prob = decision.astype(float) if args.binary else prob
    try:
        path = atomic_savez(out, {
            "prob": out_prob, "decision": decision,
            **{f"mse_t_{k}": mse_over_time(v, prob) for k, v in truth.items()}, **extra},
                            compress=False)
    except OSError as exc:
        raise DesimError(f"cannot write {args.out!r}: {exc.strerror}; choose a writable path") from None
    if args.json:
        from desim_cli.output import print_json

        print_json(info)
    else:
        print(
            f"{args.predictor}: MSE {info['mse_vs_previous_state']:.4g} vs P(w(t) | S(t-1)), "
            f"{info['mse_vs_current_state']:.4g} vs P(w(t) | S(t)), accuracy {info['accuracy']:.3f}, "
            f"F1 active {info['active']['f1']:.3f} / silent {info['silent']['f1']:.3f} "
            f"on rows {n_train}..{T - 1}; wrote {path}"
        )
    return 0
