"""The frozen scenario: every parameter of the paper's Table I and every choice it leaves open.

Each section is a frozen dataclass whose field names are the TOML keys, so
``[uav] battery_j = 10000`` sets :attr:`UavSpec.battery_j`. A field's
``metadata["doc"]`` is its one-line meaning, printed by
``desim-uav scenario show``; ``metadata["paper"]`` names the paper's symbol.
A field's ``metadata["rule"]`` (:class:`desim_uav.checks.Rule`, made by :func:`_f` from its ``bounds``
``(lo, hi, why)`` or ``choices``) is what the validator accepts: for a number the closed interval and what
the bounds stand for (docs/MODEL.md, "The range of
every number"). Inside these ranges every quantity the model derives stays
finite in 64-bit floating point and every count fits the run record.

Construction validates the whole scenario and raises
:class:`~desim_uav.errors.ScenarioError` listing every problem at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

from desim_uav import checks
from desim_uav.scenario.build import apply_dotted, scenario_from_dict, sections_of
from desim_uav.scenario.validate import validate_scenario

#: the largest whole number a count may hold: the run record keeps batteries, ages, device indices and
#: costs as 32-bit integers
MAX_WHOLE = 2**31 - 1
#: the largest grid side: the run record keeps grid indices as 16-bit integers
MAX_CELLS = 2**15 - 1
_WHOLE = "counts, batteries and ages are 32-bit integers in the run record"


def _whole(lo: int, hi: int = MAX_WHOLE, why: str = _WHOLE) -> tuple[int, int, str]:
    return (lo, hi, why)


LENGTH = (1e-3, 1e7, "a length: 1 mm to 10,000 km")
SPEED = (1e-3, 1e5, "a speed: 1 mm/s to 100 km/s")
ROTOR = (1e-6, 1e6, "a rotor constant: 1e-06 to 1e+06 in its unit")
LEVEL_DB = (-300.0, 300.0, "a level in dB or dBm: -300 to 300")
SIGNAL = (1e-6, 1e15, "1e-06 to 1e+15")
WEIGHT = (0.0, 1e12, "a reward weight: 0 to 1e+12")


def _f(default: Any, doc: str, paper: str = "", choices: tuple[str, ...] = (), bounds: tuple | None = None) -> Any:
    """A field with its doc line, its paper symbol and its rule (:mod:`desim_uav.checks`): one of ``choices``,
    a flag for a boolean default, a whole or real number within ``bounds`` = (lo, hi, why)."""
    meta: dict[str, Any] = {"doc": doc, "paper": paper}
    if choices:
        meta.update(checks.choice(*choices))
    elif isinstance(default, bool):
        meta.update(checks.flag())
    elif bounds is not None:
        lo, hi, why = bounds
        meta.update(checks.whole(lo, hi, why) if isinstance(default, int) else checks.real(lo, hi, why))
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class GridSpec:
    cells: int = _f(11, "the grid is cells x cells points, spacing_m apart, BS at the centre", "11x11",
                    bounds=_whole(2, MAX_CELLS, "grid indices are 16-bit integers in the run record"))
    spacing_m: float = _f(100.0, "distance between neighbouring grid points (m)", "L_g", bounds=LENGTH)


@dataclass(frozen=True)
class BaseStationSpec:
    height_m: float = _f(15.0, "BS antenna height (m)", "h_BS", bounds=LENGTH)


@dataclass(frozen=True)
class UavSpec:
    count: int = _f(2, "number of UAVs", "U", bounds=_whole(1))
    height_m: float = _f(100.0, "flight height (m)", "h_u", bounds=LENGTH)
    speed_mps: float = _f(25.0, "cruise speed (m/s); one grid step per slot", "v_u", bounds=SPEED)
    battery_j: float = _f(10000.0, "battery capacity (J)", "E", bounds=(1e-6, 1e15, "an energy: 1 uJ to 1 PJ"))
    battery_quanta: int = _f(200, "number of energy quanta the battery is divided into", "e_max", bounds=_whole(1))
    start: Any = _f(
        "depots",
        '"depots" (UAV u takes off from corner u mod 4) or a list of U [x_m, y_m] grid points',
        "l_u(1) = l_{c,u}, eq. (P1:c)",
    )
    slot_energy: str = _f(
        "literal",
        '"literal": quanta per slot = (e_max/E) * power, as printed; "tau": power x tau seconds',
        "eq. (available_energy)",
        ("literal", "tau"),
    )


@dataclass(frozen=True)
class RotorSpec:
    """Rotary-wing propulsion constants of eq. (e_u^F) (Zeng et al.)."""

    blade_profile_power_w: float = _f(99.66, "blade profile power in hover (W)", "P_0", bounds=ROTOR)
    induced_power_w: float = _f(120.16, "induced power in hover (W)", "P_1", bounds=ROTOR)
    tip_speed_mps: float = _f(120.0, "rotor blade tip speed (m/s)", "v_tip", bounds=ROTOR)
    induced_velocity_mps: float = _f(0.002, "mean rotor-induced velocity in hover (m/s)", "v_0", bounds=ROTOR)
    fuselage_drag_ratio: float = _f(0.48, "fuselage drag ratio", "d_0", bounds=ROTOR)
    air_density_kg_m3: float = _f(1.225, "air density (kg/m^3)", "rho", bounds=ROTOR)
    rotor_solidity: float = _f(0.0001, "rotor solidity", "mu_0", bounds=ROTOR)
    rotor_disc_area_m2: float = _f(0.5, "rotor disc area (m^2)", "Z", bounds=ROTOR)


@dataclass(frozen=True)
class ChannelSpec:
    g0_db: float = _f(30.0, "channel gain at the 1 m reference distance (dB)", "g_0", bounds=LEVEL_DB)
    noise_dbm: float = _f(-100.0, "noise power (dBm)", "sigma^2", bounds=LEVEL_DB)
    bandwidth_hz: float = _f(1e6, "signal bandwidth (Hz)", "B", bounds=SIGNAL)
    packet_bits: float = _f(5e6, "packet size of a sensor update (bits)", "M", bounds=SIGNAL)


@dataclass(frozen=True)
class ChargingSpec:
    duration_slots: int = _f(15, "slots a UAV spends charging at the depot (not in the paper)",
                             bounds=_whole(0))


@dataclass(frozen=True)
class DeviceSpec:
    count: int = _f(10, "number of IoT devices", "D", bounds=_whole(1))
    positions: Any = _f(
        "uniform",
        '"uniform" (distinct random grid points from the seed) or a list of D [x_m, y_m] relative to the BS',
        "l_d",
    )


@dataclass(frozen=True)
class EventSpec:
    count: int = _f(3, "number of hidden binary Markov events", "K", bounds=_whole(1))
    eps_on: tuple[float, ...] = _f(
        (0.04, 0.04, 0.04), "K values of P(off -> on); an off period lasts 1/eps_on slots on average", "epsilon_k^1"
    )
    eps_off: tuple[float, ...] = _f(
        (0.0625, 0.0625, 0.0625), "K values of P(on -> off); an on period lasts 1/eps_off slots on average",
        "epsilon_k^0",
    )
    activation: Any = _f(
        "sparse",
        'D x K matrix p_dk, or a generator drawn from the seed: "sparse" (each event reaches each device '
        'with probability 1/2), "uniform" (p_dk ~ U(0, 1)) or "one_per_device" (device d hears event d mod K)',
        "p_dk, eq. (State_Matrix_1)",
    )
    link_strength: tuple[float, ...] = _f(
        (0.99, 0.99),
        "[low, high]: a link drawn by the sparse or one_per_device generator has p_dk ~ U(low, high)",
        "p_dk",
    )
    holding: str = _f(
        "geometric",
        'law of an on or off period (means 1/eps_off, 1/eps_on kept): "geometric" (the Markov chain), or '
        'the what-ifs "deterministic" (exactly 1/eps slots, a whole number) and "lognormal" (CV holding_cv)',
        "eq. (State_Matrix)",
        ("geometric", "deterministic", "lognormal"),
    )
    holding_cv: float = _f(
        0.5, 'coefficient of variation of a period under holding = "lognormal" (read by that law only); > 0',
        bounds=(1e-6, 100.0, "a coefficient of variation: 1e-06 to 100"),
    )


@dataclass(frozen=True)
class AoiSpec:
    a_max: int = _f(50, "AoI ceiling", "A_max", bounds=_whole(1))
    initial: int = _f(1, "AoI of every device before the first slot", bounds=_whole(1))
    reset: str = _f(
        "delivery",
        '"delivery": reset when scheduled and active; "schedule": the literal eq. (AoI_update)',
        "eq. (AoI_update)",
        ("delivery", "schedule"),
    )


@dataclass(frozen=True)
class RewardSpec:
    zeta1: float = _f(25.0, "weight of device transmit power in eq. (reward_function)", "zeta_1", bounds=WEIGHT)
    zeta2: float = _f(500.0, "weight of regret in eq. (reward_function)", "zeta_2", bounds=WEIGHT)
    power_unit: str = _f(
        "nW",
        "unit of P_d inside the reward: W, nW, or normalized (P_d / P_d at distance h_u)",
        "",
        ("W", "nW", "normalized"),
    )
    regret_per_device: bool = _f(
        True,
        "R(t) enters r(t) averaged over the D devices, as A_d and P_d do: zeta2 R(t) / D; false: zeta2 R(t)",
        "eq. (reward_function)",
    )
    idle_regret: bool = _f(
        True,
        "an idle UAV counts in omega_t as a wasted resource; false: only resources given to silent devices",
        "omega_t",
    )


@dataclass(frozen=True)
class ConflictSpec:
    duplicate_device: str = _f(
        "first_wins",
        "two UAVs pick one device: the lower-index UAV serves, the other idles; or error",
        "",
        ("first_wins", "error"),
    )
    off_grid_move: str = _f(
        "hover", "a move that leaves the grid: hover instead, or error", "", ("hover", "error")
    )


@dataclass(frozen=True)
class ObservationSpec:
    history: str = _f(
        "all",
        '"all": the BS sees W(0..t-1); "served": only the activity of devices it served',
        "Sec. IV",
        ("all", "served"),
    )
    predictor: str = _f(
        "fa",
        "traffic predictor feeding the observation's prob field",
        "Sec. IV",
        ("stationary", "fa", "bayes", "lstm", "genie"),
    )
    lstm_train_slots: int = _f(
        10_000,
        "slots of activity drawn from the scenario's own model (predictor stream) to train the lstm "
        "predictor, once per traffic model and process",
        "Sec. IV-B",
        bounds=_whole(200),
    )
    lstm_output: str = _f(
        "binary",
        'what the lstm predictor hands on: "binary", the predicted activity vector W(t) (p > 0.5), '
        'or "probability", its P(w_d(t) = 1)',
        "Sec. V-A.1",
        ("binary", "probability"),
    )
    view: str = _f(
        "global",
        'what each UAV agent of the parallel env and of drl-ind / drl-vdn observes: "global", the whole state; '
        '"local", the other UAVs\' battery and away entries withheld (0)',
        "",
        ("global", "local"),
    )


@dataclass(frozen=True)
class SimSpec:
    slots: int = _f(2000, "default horizon T when --slots is not given", bounds=_whole(1))
    warmup: int = _f(0, "slots dropped from the front before metrics are computed", bounds=_whole(0))
    fixed_world: bool = _f(
        True,
        "draw device positions and generated p_dk from the scenario's seed, so --seed and "
        "replications vary only the traffic and the policies; false: from the run seed",
    )


@dataclass(frozen=True)
class Scenario:
    """A validated, immutable scenario.

    Build one from a preset (:func:`desim_uav.scenario.preset`), a TOML file
    (:func:`desim_uav.scenario.load_scenario`), a nested dict
    (:meth:`from_dict`) or directly in Python. Derive variants with
    :meth:`override`, e.g. ``sc.override({"devices.count": 20})``.
    """

    name: str = "custom"
    seed: int = 0
    grid: GridSpec = field(default_factory=GridSpec)
    bs: BaseStationSpec = field(default_factory=BaseStationSpec)
    uav: UavSpec = field(default_factory=UavSpec)
    rotor: RotorSpec = field(default_factory=RotorSpec)
    channel: ChannelSpec = field(default_factory=ChannelSpec)
    charging: ChargingSpec = field(default_factory=ChargingSpec)
    devices: DeviceSpec = field(default_factory=DeviceSpec)
    events: EventSpec = field(default_factory=EventSpec)
    aoi: AoiSpec = field(default_factory=AoiSpec)
    reward: RewardSpec = field(default_factory=RewardSpec)
    conflicts: ConflictSpec = field(default_factory=ConflictSpec)
    observation: ObservationSpec = field(default_factory=ObservationSpec)
    sim: SimSpec = field(default_factory=SimSpec)

    def __post_init__(self) -> None:
        validate_scenario(self)

    # -- conversions -----------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Nested plain-Python dict (lists, not tuples), the inverse of :meth:`from_dict`."""
        out: dict[str, Any] = {"name": self.name, "seed": self.seed}
        for sec in SECTIONS:
            obj = getattr(self, sec)
            out[sec] = {f.name: _plain(getattr(obj, f.name)) for f in fields(obj)}
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario:
        """Build from a nested dict with every key optional (defaults are the ``paper`` values).

        Unknown keys, wrong types and every other problem are reported together.
        """
        return scenario_from_dict(data, None, cls)

    def override(self, changes: dict[str, Any]) -> Scenario:
        """A new validated scenario with dotted keys replaced, e.g. ``{"uav.count": 4}``."""
        data = self.to_dict()
        apply_dotted(data, changes)
        return scenario_from_dict(data, None, type(self))


#: section name -> section dataclass, in the order of :class:`Scenario`'s fields
SECTIONS: dict[str, type] = sections_of(Scenario)

def _plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value
