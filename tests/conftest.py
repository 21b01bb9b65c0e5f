from __future__ import annotations

import numpy as np
import pytest

from desim_uav.scenario import preset


@pytest.fixture
def paper():
    return preset("paper")


def always_active(d: int, k: int = 1) -> dict:
    """Events that start on and never switch off, with p_dk = 1: every device always active."""
    return {
        "events.count": k,
        "events.eps_on": [0.5] * k,
        "events.eps_off": [0.0] * k,
        "events.activation": np.ones((d, k)).tolist(),
    }
