"""Traffic prediction (Sec. IV): forward algorithm, exact Bayesian filter, EM fitting, LSTM.

Batch use on a trace: :func:`desim_uav.prediction.forward.predict`; inside a
simulation: the :class:`~desim_uav.prediction.base.Predictor` objects made by
:func:`make_predictor`. ``desim_uav.prediction`` never imports torch; only
``desim_uav.prediction.lstm`` does.
"""

from __future__ import annotations

from desim_uav.prediction.base import (
    ForwardPredictor,
    GeniePredictor,
    Predictor,
    StationaryPredictor,
    make_predictor,
    predictor_names,
)

__all__ = [
    "ForwardPredictor",
    "GeniePredictor",
    "Predictor",
    "StationaryPredictor",
    "make_predictor",
    "predictor_names",
]
