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


def regret(scheduled, active, resources: int | None = None) -> int:
    """R(t) = min(omega_t, eta_t), Sec. II-C.2.

    eta_t counts active devices left unserved. omega_t counts the resources
    that carried no packet: with ``resources`` (the U UAVs, ``reward.idle_regret
    = true``, docs/MODEL.md#idle-regret) every resource not given to an active
    device, idle ones included; without it, only resources given to silent
    devices. ``scheduled`` and ``active`` are (D,) booleans.
    """
    scheduled = np.asarray(scheduled, dtype=bool)
    active = np.asarray(active, dtype=bool)
    delivered = int(np.count_nonzero(scheduled & active))
    if resources is None:
        omega = int(np.count_nonzero(scheduled & ~active))
    else:
        omega = resources - delivered
    eta = int(np.count_nonzero(active)) - delivered
    return min(omega, eta)
