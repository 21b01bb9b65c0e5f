"""Line-of-sight channel, relay energy and device transmit power (Sec. II-A, II-C)."""

from __future__ import annotations

import numpy as np


def db_to_linear(db: float) -> float:
    """10^(dB/10)."""
    return 10.0 ** (db / 10.0)


def dbm_to_watts(dbm: float) -> float:
    """10^((dBm - 30)/10) W; -100 dBm is 1e-13 W."""
    return 10.0 ** ((dbm - 30.0) / 10.0)


def snr_factor(packet_bits: float, bandwidth_hz: float) -> float:
    """2^(M/B) - 1, the SNR a packet of M bits needs in one use of bandwidth B (Shannon)."""
    return 2.0 ** (packet_bits / bandwidth_hz) - 1.0


def channel_gain_uav_bs(xy_uav, h_uav: float, h_bs: float, g0: float):
    """g_{u,BS} = g0 / (|h_u - h_BS|^2 + ||l_u||^2), eq. (3); ``xy_uav`` (..., 2) in metres from the BS.

    A UAV at the BS's own position (h_u = h_BS, above the centre point) has an infinite gain, so its
    relay energy is 0.
    """
    xy = np.asarray(xy_uav, dtype=float)
    with np.errstate(divide="ignore"):
        return g0 / ((h_uav - h_bs) ** 2 + np.sum(xy * xy, axis=-1))


def relay_energy_quanta(gain, noise_w: float, snr: float, quanta_per_joule: float):
    """e_u^t = (e_max/E) * sigma^2 / g_{u,BS} * (2^(M/B) - 1), Sec. II-A (quanta, before the ceiling)."""
    return quanta_per_joule * noise_w / np.asarray(gain, dtype=float) * snr


def device_tx_power_w(dist2_horizontal, height_m: float, noise_w: float, g0: float, snr: float):
    """P_d = (2^(M/B) - 1) * sigma^2 / g0 * (L_du^2 + h^2), Sec. II-C.3 (watts).

    ``dist2_horizontal`` is the squared horizontal distance L_du^2 to the receiver
    and ``height_m`` its height: h_u for a UAV, h_BS for the direct-to-BS fallback.
    """
    return snr * noise_w / g0 * (np.asarray(dist2_horizontal, dtype=float) + height_m**2)
