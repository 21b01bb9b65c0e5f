"""Named scenarios.

``paper``
    Table I literally. The paper does not give K, epsilon or p_dk; we choose
    D = 10 and U = 2 as in Figs. 4b, 8 and 9, and K = 3 events that stay off
    25 slots and on 16 slots on average (eps_on = 0.04, eps_off = 0.0625),
    each reaching each device with probability 1/2 and then with p_dk = 0.99.
    This matches every traffic figure the paper states: 48 % of device-slots
    active (its confusion counts: 50 of 100), 94.4 % Bayes-optimal accuracy
    (94 %), the FA's MSE against P(w(t) = 1 | S(t - 1)) below 0.5 % from
    slot 1 on, and it leaves room to learn: serving every active device
    every slot ages 0.62x random walk (docs/MODEL.md#paper-traffic).
``paper-slow``
    The same network with slowly switching events (eps ~ 0.004-0.008,
    stationary on-probabilities 1/3, 1/2, 2/3) and p_dk ~ U(0.8, 1) on the
    links: 52 % active, 94.5 % accuracy, but serve-all ages 0.85x random walk,
    so no schedule can beat random walk by much.
``physical``
    ``paper`` with the rotor constants that Table I seems to have mis-transcribed
    (v0 = 4.03 m/s, solidity 0.05, disc area 0.503 m^2, as in Zeng et al.),
    energy charged as power x tau, and a 500 kJ battery (see docs/MODEL.md).
``dense``
    What-if: 100 devices, 8 UAVs, 5 faster events, p_dk ~ U(0, 1).
``bursty``
    What-if: rare, short, intense events (eps_on 0.02, eps_off 0.3, strong p_dk).
``memoryless``
    eps_on + eps_off = 1: traffic is i.i.d. over slots, the regime in which
    the closed-form AoI of random walk holds.
"""

from __future__ import annotations

from typing import Any

from desim_uav.errors import DesimError
from desim_uav.scenario.build import scenario_from_dict
from desim_uav.scenario.schema import Scenario

_PAPER: dict[str, Any] = {"name": "paper"}

_PRESETS: dict[str, dict[str, Any]] = {
    "paper": _PAPER,
    "paper-slow": {
        "name": "paper-slow",
        "events": {
            "eps_on": [0.004, 0.006, 0.008],
            "eps_off": [0.008, 0.006, 0.004],
            "link_strength": [0.8, 1.0],
        },
    },
    "physical": {
        "name": "physical",
        "uav": {"slot_energy": "tau", "battery_j": 500_000.0, "battery_quanta": 2000},
        "rotor": {
            "induced_velocity_mps": 4.03,
            "rotor_solidity": 0.05,
            "rotor_disc_area_m2": 0.503,
        },
    },
    "dense": {
        "name": "dense",
        "uav": {"count": 8},
        "devices": {"count": 100},
        "events": {
            "count": 5,
            "eps_on": [0.05, 0.1, 0.1, 0.2, 0.3],
            "eps_off": [0.3, 0.3, 0.2, 0.2, 0.1],
            "activation": "uniform",
        },
    },
    "bursty": {
        "name": "bursty",
        "events": {
            "count": 3,
            "eps_on": [0.02, 0.02, 0.02],
            "eps_off": [0.3, 0.3, 0.3],
            "activation": "one_per_device",
            "link_strength": [0.6, 1.0],
        },
    },
    "memoryless": {
        "name": "memoryless",
        "events": {"count": 3, "eps_on": [0.25, 0.5, 0.75], "eps_off": [0.75, 0.5, 0.25]},
    },
}


def preset_names() -> list[str]:
    """Names accepted wherever a scenario is expected."""
    return sorted(_PRESETS)


def preset_dict(name: str) -> dict[str, Any]:
    """The overrides of preset ``name`` over the schema defaults (which are ``paper``)."""
    if name not in _PRESETS:
        raise DesimError(
            f"unknown scenario preset {name!r}; choose one of {', '.join(preset_names())} "
            "or give a path to a .toml file"
        )
    import copy

    return copy.deepcopy(_PRESETS[name])


def preset(name: str) -> Any:
    """The validated :class:`~desim_uav.scenario.schema.Scenario` of preset ``name``."""
    return scenario_from_dict(preset_dict(name), None, Scenario)
