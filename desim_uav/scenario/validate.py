"""Semantic validation of a :class:`~desim_uav.scenario.schema.Scenario`.

Every check appends ``"field.path: problem; expected ..."`` to one list, so a
user sees every mistake in one go. Type and unknown-key errors from the dict
builder are merged into the same list before construction.
"""

from __future__ import annotations

import math
from dataclasses import fields, is_dataclass
from numbers import Real
from typing import Any

from desim_uav.errors import ScenarioError

ACTIVATION_GENERATORS = ("sparse", "uniform", "one_per_device")


def _is_num(x: Any) -> bool:
    return isinstance(x, Real) and not isinstance(x, bool)


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


class _Checker:
    def __init__(self) -> None:
        self.errors: list[str] = []
        self._paths: set[str] = set()

    def err(self, path: str, msg: str) -> None:
        """Record a problem; one per field path (a wrong type is not reported again by a range check)."""
        if path not in self._paths:
            self._paths.add(path)
            self.errors.append(f"{path}: {msg}")

    def finite(self, path: str, x: Any) -> bool:
        if not _is_num(x):
            self.err(path, f"expected a number, got {x!r}")
            return False
        if not math.isfinite(float(x)):
            self.err(path, f"must be finite, got {x!r}")
            return False
        return True

    def positive(self, path: str, x: Any) -> None:
        if self.finite(path, x) and x <= 0:
            self.err(path, f"must be > 0, got {x!r}")

    def nonneg(self, path: str, x: Any) -> None:
        if self.finite(path, x) and x < 0:
            self.err(path, f"must be >= 0, got {x!r}")

    def count(self, path: str, x: Any, minimum: int = 1) -> bool:
        if not _is_int(x):
            self.err(path, f"expected a whole number, got {x!r}")
            return False
        if x < minimum:
            self.err(path, f"must be >= {minimum}, got {x}")
            return False
        return True

    def prob(self, path: str, x: Any) -> bool:
        if not self.finite(path, x):
            return False
        if not 0.0 <= x <= 1.0:
            self.err(path, f"is a probability and must lie in [0, 1], got {x!r}")
            return False
        return True

    def choice(self, path: str, x: Any, choices: tuple[str, ...]) -> None:
        if x not in choices:
            opts = ", ".join(repr(c) for c in choices)
            self.err(path, f"must be one of {opts}, got {x!r}")


def _check_points(c: _Checker, path: str, pts: Any, n: int, count_path: str, half: float) -> None:
    if not isinstance(pts, (list, tuple)):
        c.err(path, f"expected a list of [x_m, y_m] pairs or a keyword, got {pts!r}")
        return
    if len(pts) != n:
        c.err(path, f"has {len(pts)} positions but {count_path} is {n}")
    for i, p in enumerate(pts):
        ip = f"{path}[{i}]"
        if not isinstance(p, (list, tuple)) or len(p) != 2:
            c.err(ip, f"expected [x_m, y_m], got {p!r}")
            continue
        ok = c.finite(ip + "[0]", p[0]) & c.finite(ip + "[1]", p[1])
        if ok and (abs(p[0]) > half + 1e-9 or abs(p[1]) > half + 1e-9):
            c.err(ip, f"{list(p)} is off the grid; |x| and |y| must be <= {half:g} m")


def _check_holding(c: _Checker, e: Any) -> None:
    """A non-geometric ``events.holding`` needs every 1/eps (a mean period) to exist, and whole for deterministic."""
    from desim_uav.model.holding import whole_period

    law = e.holding
    for key in ("eps_on", "eps_off"):
        vals = getattr(e, key)
        if not isinstance(vals, (list, tuple)):
            continue
        for i, v in enumerate(vals):
            if not (_is_num(v) and 0.0 <= v <= 1.0):
                continue  # reported above
            path = f"events.{key}[{i}]"
            if v == 0:
                c.err(
                    path,
                    f'holding = "{law}" needs {key} > 0 (1/{key} is the mean period); a state that is '
                    'never left exists only under holding = "geometric"',
                )
            elif law == "deterministic" and whole_period(v) is None:
                m = 1.0 / v
                lo, hi = max(1, math.floor(m)), math.floor(m) + 1
                c.err(
                    path,
                    f'holding = "deterministic" needs 1/{key} to be a whole number of slots, got '
                    f"1/{v:g} = {m:.2f}; use e.g. {1 / lo:.6g} ({lo} slots) or {1 / hi:.6g} ({hi} slots)",
                )


def validate_scenario(sc: Any) -> None:
    """Raise :class:`ScenarioError` listing every problem of ``sc``; return ``None`` if valid."""
    c = _Checker()
    if not _is_int(sc.seed) or sc.seed < 0:
        c.err("seed", f"must be a whole number >= 0, got {sc.seed!r}")

    # every numeric field must be finite, string fields must be one of their choices
    for section in fields(sc):
        obj, sec = getattr(sc, section.name), section.name
        if not is_dataclass(obj):
            continue
        for f in fields(obj):
            v = getattr(obj, f.name)
            path = f"{sec}.{f.name}"
            if f.metadata.get("choices"):
                c.choice(path, v, f.metadata["choices"])
            elif isinstance(f.default, (int, float)) and not isinstance(f.default, bool):
                c.finite(path, v)

    g, u, d, e = sc.grid, sc.uav, sc.devices, sc.events
    grid_ok = c.count("grid.cells", g.cells, minimum=2)
    c.positive("grid.spacing_m", g.spacing_m)
    c.positive("bs.height_m", sc.bs.height_m)
    c.count("uav.count", u.count)
    c.positive("uav.height_m", u.height_m)
    c.positive("uav.speed_mps", u.speed_mps)
    c.positive("uav.battery_j", u.battery_j)
    c.count("uav.battery_quanta", u.battery_quanta)
    for f in fields(sc.rotor):
        c.positive(f"rotor.{f.name}", getattr(sc.rotor, f.name))
    c.positive("channel.bandwidth_hz", sc.channel.bandwidth_hz)
    c.positive("channel.packet_bits", sc.channel.packet_bits)
    c.count("charging.duration_slots", sc.charging.duration_slots, minimum=0)
    dev_ok = c.count("devices.count", d.count)
    k_ok = c.count("events.count", e.count)
    amax_ok = c.count("aoi.a_max", sc.aoi.a_max)
    if c.count("aoi.initial", sc.aoi.initial) and amax_ok and sc.aoi.initial > sc.aoi.a_max:
        c.err("aoi.initial", f"must be <= aoi.a_max ({sc.aoi.a_max}), got {sc.aoi.initial}")
    c.nonneg("reward.zeta1", sc.reward.zeta1)
    c.nonneg("reward.zeta2", sc.reward.zeta2)
    c.count("sim.slots", sc.sim.slots)
    c.count("observation.lstm_train_slots", sc.observation.lstm_train_slots, minimum=200)
    if not isinstance(sc.sim.fixed_world, bool):
        c.err("sim.fixed_world", f"must be true or false, got {sc.sim.fixed_world!r}")
    if c.count("sim.warmup", sc.sim.warmup, minimum=0) and _is_int(sc.sim.slots):
        if sc.sim.warmup >= sc.sim.slots:
            c.err("sim.warmup", f"must be < sim.slots ({sc.sim.slots}), got {sc.sim.warmup}")

    half = (g.cells - 1) / 2 * g.spacing_m if grid_ok and _is_num(g.spacing_m) else math.inf

    # positions
    if isinstance(d.positions, str):
        c.choice("devices.positions", d.positions, ("uniform",))
    elif dev_ok:
        _check_points(c, "devices.positions", d.positions, d.count, "devices.count", half)
    if isinstance(u.start, str):
        c.choice("uav.start", u.start, ("depots",))
    elif _is_int(u.count):
        _check_points(c, "uav.start", u.start, u.count, "uav.count", half)

    # event chains
    for key in ("eps_on", "eps_off"):
        vals = getattr(e, key)
        path = f"events.{key}"
        if not isinstance(vals, (list, tuple)):
            c.err(path, f"expected a list of {e.count} probabilities, got {vals!r}")
            continue
        if k_ok and len(vals) != e.count:
            c.err(path, f"has {len(vals)} values but events.count is {e.count}")
        for i, v in enumerate(vals):
            c.prob(f"{path}[{i}]", v)
    if isinstance(e.eps_on, (list, tuple)) and isinstance(e.eps_off, (list, tuple)):
        for i, (a, b) in enumerate(zip(e.eps_on, e.eps_off, strict=False)):
            if _is_num(a) and _is_num(b) and a == 0 and b == 0:
                c.err(
                    f"events.eps_on[{i}]",
                    "eps_on and eps_off are both 0, so event "
                    f"{i} never moves and has no stationary distribution; make one of them > 0",
                )
    c.positive("events.holding_cv", e.holding_cv)
    if e.holding in ("deterministic", "lognormal"):
        _check_holding(c, e)

    # activation matrix
    ls = e.link_strength
    if not isinstance(ls, (list, tuple)) or len(ls) != 2:
        c.err("events.link_strength", f"expected [low, high], two probabilities, got {ls!r}")
    elif c.prob("events.link_strength[0]", ls[0]) & c.prob("events.link_strength[1]", ls[1]) and ls[0] > ls[1]:
        c.err("events.link_strength", f"low must be <= high, got {list(ls)}; swap them")
    act = e.activation
    if isinstance(act, str):
        c.choice("events.activation", act, ACTIVATION_GENERATORS)
    elif not isinstance(act, (list, tuple)):
        c.err("events.activation", f"expected a D x K list of lists or a generator name, got {act!r}")
    else:
        if dev_ok and len(act) != d.count:
            c.err("events.activation", f"has {len(act)} rows but devices.count is {d.count}")
        for i, row in enumerate(act):
            rp = f"events.activation[{i}]"
            if not isinstance(row, (list, tuple)):
                c.err(rp, f"expected a list of {e.count} probabilities, got {row!r}")
                continue
            if k_ok and len(row) != e.count:
                c.err(rp, f"has {len(row)} columns but events.count is {e.count}")
            for j, v in enumerate(row):
                c.prob(f"{rp}[{j}]", v)

    # the battery must at least carry a UAV from the far corner of the grid home
    if not c.errors:
        from desim_uav.model.energy import slot_costs

        costs = slot_costs(sc)
        worst_trip = (g.cells - 1) * costs.fly  # farthest cell from its nearest corner
        need = worst_trip + costs.max_service + costs.fly
        if u.battery_quanta < need:
            c.err(
                "uav.battery_j",
                f"a full battery ({u.battery_j:g} J = {u.battery_quanta} quanta) cannot cover one slot "
                f"of service plus the trip home from the grid centre ({need} quanta); raise it to at "
                f"least {need * u.battery_j / u.battery_quanta:g} J",
            )
    if c.errors:
        raise ScenarioError(c.errors)
