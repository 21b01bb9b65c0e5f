"""One predictor on one trace, in a fresh process, so that its peak memory is its own (Table II).

``python -m paper_figures.predictor_probe '{"predictor": "lstm", "scenario": "paper", ...}'``
prints one JSON object: the KPIs of :mod:`desim_uav.prediction.kpi` on the
held-out rows, the seconds spent training (LSTM) or filtering (FA, Bayes), and
the process's peak resident memory (Linux ``VmHWM``) after its imports and at
the end. The trace is drawn from the scenario's traffic model with
:func:`desim_uav.prediction.synthetic.sample_activity`.
"""

from __future__ import annotations

import json
import sys
import time

from desim_uav.resources import peak_rss_mb


def probe(spec: dict) -> dict:
    import numpy as np

    from desim_uav.model.traffic import activation_probability
    from desim_uav.prediction.kpi import classification, mse
    from desim_uav.prediction.synthetic import sample_activity
    from desim_uav.scenario import load_scenario
    from desim_uav.world import build_world

    if spec["predictor"] == "lstm":
        from desim_uav.prediction.lstm import LstmConfig, LstmModel
    else:
        from desim_uav.prediction.forward import predict
        from desim_uav.prediction.joint import JointChain
    rss_imports = peak_rss_mb()
    world = build_world(load_scenario(spec["scenario"]))
    w, s = sample_activity(world.eps_on, world.eps_off, world.activation, spec["slots"], spec["seed"])
    n_train = spec["train_slots"]
    t0 = time.perf_counter()
    out: dict = {"predictor": spec["predictor"], "devices": int(w.shape[1]), "slots": int(w.shape[0]),
                 "train_slots": n_train}
    if spec["predictor"] == "lstm":
        model = LstmModel(w.shape[1], LstmConfig(seed=spec["lstm_seed"], max_epochs=spec["max_epochs"]))
        rep = model.fit(w[:n_train])
        out["train_seconds"] = rep.seconds
        out["epochs"] = len(rep.train_loss)
        t1 = time.perf_counter()
        prob = model.predict(w)
    else:
        chain = JointChain.from_params(world.eps_on, world.eps_off, world.activation)
        t1 = time.perf_counter()
        prob = predict(chain, w, spec["predictor"])
        out["train_seconds"] = 0.0
    out["predict_seconds"] = time.perf_counter() - t1
    out["seconds"] = time.perf_counter() - t0
    held = slice(n_train, w.shape[0])
    truth = activation_probability(s, world.activation)
    out["mse"] = mse(truth[held], prob[held])
    out.update(classification(w[held], (prob[held] > 0.5).astype(np.int8)))
    out["peak_rss_mb"] = peak_rss_mb()
    out["peak_rss_after_imports_mb"] = rss_imports
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    print(json.dumps(probe(json.loads(argv[0]))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
