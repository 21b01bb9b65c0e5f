"""The immediate reward of eq. (reward_function)."""

from __future__ import annotations

POWER_SCALE = {"W": 1.0, "nW": 1e9}


def power_in_reward_unit(power_w: float, unit: str, reference_w: float) -> float:
    """P_d expressed in ``reward.power_unit``: W, nW, or normalized by ``reference_w``.

    In watts P_d is about 1e-11 to 1e-9, which would make zeta_1 = 25
    meaningless (docs/MODEL.md#power-unit), hence the explicit unit.
    """
    if unit == "normalized":
        return power_w / reference_w
    return power_w * POWER_SCALE[unit]


def immediate_reward(mean_aoi: float, mean_power: float, regret: float, zeta1: float, zeta2: float) -> float:
    """r(t) = -(1/D) sum_d (A_d(t) + zeta1 P_d(t)) - zeta2 R(t), eq. (reward_function).

    ``mean_aoi`` is (1/D) sum_d A_d(t), ``mean_power`` is (1/D) sum_d P_d(t)
    already in the reward's power unit; zeta1 weighs power and zeta2 regret, as
    in P1 (the prose of Sec. VI swaps the names in places). The simulator passes
    :func:`regret_weight` as ``zeta2``.
    """
    return -(mean_aoi + zeta1 * mean_power) - zeta2 * regret


def regret_shares(regret: int, taken: list[int], delivered: list[int], resources: int) -> tuple[list[int], float, float]:
    """R(t) of Sec. II-C.2 split over the wasted resources it counts, for reward decomposition.

    omega_t = ``resources`` - |delivered| resources carried no packet (``resources`` is U with
    ``reward.idle_regret``, else the number of scheduled devices) and R(t) = min(omega_t, eta_t), so
    each wasted resource carries R(t) / omega_t. Returns the scheduled devices that were silent
    (one wasted resource each), that share, and the idle resources' total share; the shares sum to
    R(t) (docs/MODEL.md#reward-decomposition).
    """
    if not regret:
        return [], 0.0, 0.0
    omega = resources - len(delivered)
    silent = [d for d in taken if d not in delivered]
    share = regret / omega
    return silent, share, share * (omega - len(silent))


def regret_weight(zeta2: float, per_device: bool, n_devices: int) -> float:
    """The weight of R(t) in r(t): zeta2 / D with ``reward.regret_per_device`` (R(t) averaged over the
    devices as A_d and P_d are, docs/MODEL.md#regret-weight), else zeta2 as eq. (reward_function) prints it."""
    return zeta2 / n_devices if per_device else zeta2
