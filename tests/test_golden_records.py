"""Every recorded array of a few fixed runs stays bit for bit what it is: the guard for speed work.

The integer and boolean arrays (events, activity, ages, served devices, batteries, modes, cells, regret,
deliveries, ...) are hashed exactly; the float arrays (transmit powers in W) are compared by their sums to
rounding. A change that alters any of them changes the model's outputs and must say so by updating these
fingerprints in the same commit.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from analysis import simulate
from desim_uav.scenario import preset

GOLDEN = [
    ("greedy", "paper", {}, "89ead0488c003fd8", 1.6829221100000002e-06),
    ("greedy-blind", "paper", {}, "cba6c57f06da728e", 5.240743750000001e-07),
    ("random", "paper", {}, "52bfe6021ab63e2b", 2.54621166e-06),
    ("tdma", "paper", {}, "e77ad56b65e017ec", 1.3550885075000002e-06),
    ("genie", "dense", {}, "985a937721a91f6f", 4.5358917125e-06),
    ("greedy", "paper", {"devices.count": 100, "uav.count": 8}, "3f4e602ffefd59c3", 3.9182556175e-06),
]


@pytest.mark.parametrize("spec, name, over, digest, power", GOLDEN)
def test_records_are_bit_identical(spec, name, over, digest, power):
    rec = simulate(preset(name).override(over), spec, 2000, seed=7, full=True)
    h = hashlib.sha256()
    for key in sorted(rec.arrays):
        a = np.ascontiguousarray(rec.arrays[key])
        if a.dtype.kind in "biu":
            h.update(key.encode())
            h.update(a.astype(np.int64).tobytes())
    assert h.hexdigest()[:16] == digest
    assert float(rec.arrays["tx_power_w"].sum()) == pytest.approx(power, rel=1e-12)
    assert float(rec.arrays["power_sum_w"].sum()) == pytest.approx(power, rel=1e-12)
