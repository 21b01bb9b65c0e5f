from __future__ import annotations

import numpy as np
import pytest

from desim_uav.scenario import preset


@pytest.fixture(autouse=True, scope="session")
def _sb3_logs_in_pytests_folder(tmp_path_factory):
    """Stable-Baselines3 makes a log folder for every training, in /tmp unless $SB3_LOGDIR names one."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3")))
        yield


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
