"""Independent random streams spawned from one master seed (common random numbers).

Each consumer gets its own :class:`numpy.random.Generator` from
``SeedSequence(seed, spawn_key=(index, ...))`` with a fixed index per name, so
the event and activity trace for a seed never depends on the policy, the number
of UAVs or the predictor: those draw from streams of their own.
"""

from __future__ import annotations

import numpy as np

STREAMS = {
    "positions": 0,
    "activation": 1,
    "traffic": 2,
    "events": 3,  # one child per event chain: (3, k)
    "policy": 4,
    "predictor": 5,
}


def stream(seed: int, name: str, *sub: int) -> np.random.Generator:
    """The generator for consumer ``name`` (see :data:`STREAMS`), optionally sub-indexed."""
    key = (STREAMS[name], *sub)
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=key)))
