"""One predictor on one trace, in a fresh process, so that its peak memory is its own (Table II).

``python -m paper_figures.predictor_probe '{"predictor": "lstm", "scenario": "paper", ...}'``
prints one JSON object: the KPIs of :mod:`desim_uav.prediction.kpi` on the
held-out rows (accuracy, confusion, both MSE readings), the seconds spent
training (LSTM) or filtering (FA, Bayes), and the process's peak resident
memory (Linux ``VmHWM``) after its imports and at the end.

The trace is drawn from the scenario's traffic model (with its holding-time
law) by :func:`desim_uav.prediction.synthetic.sample_activity`. ``overrides``
(dotted scenario keys) derive a regime from the scenario. With
``observation.history = "served"`` the BS sees, in each slot, only the U
devices a random-walk schedule serves (U distinct devices drawn uniformly,
from the seed's ``policy`` stream): the filters condition on those only, and
the LSTM, trained on fully observed traffic as in a simulation, is fed its own
belief for the devices it did not see (as :class:`~desim_uav.prediction.lstm.LstmPredictor`).
"""

from __future__ import annotations

import json
import sys
import time

from desim_uav.resources import peak_rss_mb


def served_mask(slots: int, n_devices: int, n_uavs: int, seed: int):
    """(T, D) bool: the devices a random-walk schedule of ``n_uavs`` UAVs serves in each slot."""
    import numpy as np

    from desim_uav.streams import stream

    rng = stream(seed, "policy")
    keys = rng.random((slots, n_devices))
    picks = np.argsort(keys, axis=1)[:, : min(n_uavs, n_devices)]  # U distinct devices, uniform
    seen = np.zeros((slots, n_devices), dtype=bool)
    np.put_along_axis(seen, picks, True, axis=1)
    return seen


def _lstm_online(model, w, seen):
    """(T, D) online predictions: unseen devices enter as the model's own belief."""
    import numpy as np

    out = np.empty(w.shape, dtype=float)
    p = model.start()
    for t in range(w.shape[0]):
        out[t] = p
        p = model.step(np.where(seen[t], w[t], p).astype(np.float32))
    return out


def probe(spec: dict) -> dict:
    import numpy as np

    from desim_uav.prediction.kpi import both_mse, classification
    from desim_uav.prediction.synthetic import sample_activity
    from desim_uav.scenario import load_scenario
    from desim_uav.world import build_world

    if spec["predictor"] == "lstm":
        from desim_uav.prediction.lstm import LstmConfig, LstmModel
    else:
        from desim_uav.prediction.forward import predict
        from desim_uav.prediction.joint import JointChain
    rss_imports = peak_rss_mb()
    sc = load_scenario(spec["scenario"]).override(spec.get("overrides", {}))
    world = build_world(sc)
    ev = sc.events
    w, s = sample_activity(world.eps_on, world.eps_off, world.activation, spec["slots"], spec["seed"],
                           holding=ev.holding, holding_cv=ev.holding_cv)
    seen = None
    if sc.observation.history == "served":
        seen = served_mask(w.shape[0], w.shape[1], sc.uav.count, spec["seed"])
    n_train = spec["train_slots"]
    t0 = time.perf_counter()
    out: dict = {"predictor": spec["predictor"], "devices": int(w.shape[1]), "slots": int(w.shape[0]),
                 "train_slots": n_train, "history": sc.observation.history, "holding": ev.holding}
    if spec["predictor"] == "lstm":
        model = LstmModel(w.shape[1], LstmConfig(seed=spec["lstm_seed"], max_epochs=spec["max_epochs"]))
        rep = model.fit(w[:n_train])
        out["train_seconds"] = rep.seconds
        out["epochs"] = len(rep.train_loss)
        t1 = time.perf_counter()
        prob = model.predict(w) if seen is None else _lstm_online(model, w, seen)
    else:
        chain = JointChain.from_params(world.eps_on, world.eps_off, world.activation)
        t1 = time.perf_counter()
        prob = predict(chain, w, spec["predictor"], seen=seen)
        out["train_seconds"] = 0.0
    out["predict_seconds"] = time.perf_counter() - t1
    out["seconds"] = time.perf_counter() - t0
    held = slice(n_train, w.shape[0])
    out.update(both_mse(s, world.activation, world.eps_on, world.eps_off, prob, held))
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
