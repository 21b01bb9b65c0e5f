"""Age of information and scheduling regret (Sec. II-C)."""

from __future__ import annotations

import numpy as np


def aoi_update(a_prev, reset, a_max: int) -> np.ndarray:
    """A_d(t) of eq. (AoI_update): 1 where ``reset``, else min(A_max, A_d(t-1) + 1).

    ``reset`` is alpha_d(t) = 1 in the literal equation; with the default
    ``aoi.reset = "delivery"`` the simulator passes alpha_d(t) AND w_d(t)
    (see docs/MODEL.md).
    """
    a = np.minimum(np.asarray(a_prev) + 1, a_max)
    return np.where(np.asarray(reset, dtype=bool), 1, a)


def regret(scheduled, active) -> int:
    """R(t) = min(omega_t, eta_t), Sec. II-C.2.

    omega_t counts resources given to inactive devices, eta_t active devices
    left unserved. ``scheduled`` and ``active`` are (D,) booleans.
    """
    scheduled = np.asarray(scheduled, dtype=bool)
    active = np.asarray(active, dtype=bool)
    omega = int(np.count_nonzero(scheduled & ~active))
    eta = int(np.count_nonzero(active & ~scheduled))
    return min(omega, eta)
