"""Semantic validation of a :class:`~desim_uav.scenario.schema.Scenario`.

Every check appends ``"field.path: problem; expected ..."`` to one list, so a
user sees every mistake in one go. Type and unknown-key errors from the dict
builder are merged into the same list before construction.

One walk over the schema (:func:`desim_uav.checks.walk`) checks every field
against its declared rule (type, finiteness, bounds, flag, choices); the
checks after it relate fields to each other and bound the memory the
scenario's tables would take (:data:`MEMORY_BUDGET`). docs/MODEL.md, "The
range of every number", gives each bound and its reason.
"""

from __future__ import annotations

import math
from typing import Any

from desim_uav import checks
from desim_uav.errors import ScenarioError, show_value

ACTIVATION_GENERATORS = ("sparse", "uniform", "one_per_device")
#: the most memory one table of a scenario may take (bytes); see :func:`table_bytes`
MEMORY_BUDGET = 2**30
#: M / B (bits per Hz) must lie in this range: above it 2^(M/B) - 1, the SNR a packet needs, exceeds
#: 1e30 (and overflows at 1024); below it 2^(M/B) - 1 loses its digits to rounding
BITS_PER_HZ = (1e-9, 100.0)
#: the longest mean period 1/eps (slots) under a non-geometric holding law: its periods are 64-bit integers
MAX_PERIOD = 1e9


#: a finite number of any size: a position's coordinate
FINITE = checks.Rule("real")


def _choices(*options: str) -> checks.Rule:
    return checks.Rule("choice", choices=options)


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def _check_points(c: checks.Report, path: str, pts: Any, n: int, count_path: str, half: float) -> None:
    if not isinstance(pts, (list, tuple)):
        c.err(path, f"expected a list of [x_m, y_m] pairs or a keyword, got {show_value(pts)}")
        return
    if len(pts) != n:
        c.err(path, f"has {len(pts)} positions but {count_path} is {n}")
    for i, p in enumerate(pts):
        ip = f"{path}[{i}]"
        if not isinstance(p, (list, tuple)) or len(p) != 2:
            c.err(ip, f"expected [x_m, y_m], got {show_value(p)}")
            continue
        ok = c.check(ip + "[0]", FINITE, p[0]) & c.check(ip + "[1]", FINITE, p[1])
        if ok and (abs(p[0]) > half + 1e-9 or abs(p[1]) > half + 1e-9):
            c.err(ip, f"{show_value(list(p))} is off the grid; |x| and |y| must be <= {half:g} m")


def _check_holding(c: checks.Report, e: Any) -> None:
    """A non-geometric ``events.holding`` needs every 1/eps (a mean period) to exist, and whole for deterministic."""
    from desim_uav.model.holding import whole_period

    law = e.holding
    for key in ("eps_on", "eps_off"):
        vals = getattr(e, key)
        if not isinstance(vals, (list, tuple)):
            continue
        for i, v in enumerate(vals):
            if not (checks.is_number(v) and 0.0 <= v <= 1.0):
                continue  # reported above
            path = f"events.{key}[{i}]"
            if v == 0:
                c.err(
                    path,
                    f'holding = "{law}" needs {key} > 0 (1/{key} is the mean period); a state that is '
                    'never left exists only under holding = "geometric"',
                )
            elif 1.0 / v > MAX_PERIOD:
                c.err(
                    path,
                    f'holding = "{law}" draws periods of 1/{key} = {1.0 / v:.3g} slots on average; they must '
                    f"be <= {MAX_PERIOD:g} slots (64-bit period lengths), so {key} >= {1 / MAX_PERIOD:g}",
                )
            elif law == "deterministic" and whole_period(v) is None:
                m = 1.0 / v
                lo, hi = max(1, math.floor(m)), math.floor(m) + 1
                c.err(
                    path,
                    f'holding = "deterministic" needs 1/{key} to be a whole number of slots, got '
                    f"1/{v:g} = {m:.2f}; use e.g. {1 / lo:.6g} ({lo} slots) or {1 / hi:.6g} ({hi} slots)",
                )


def table_bytes(devices: int, cells: int, events: int, uavs: int, slots: int, lstm_slots: int) -> dict[str, float]:
    """Estimated peak bytes of the largest tables a scenario's runs build, one entry per table.

    ``power``: the (D, cells, cells) transmit powers of ``world.py`` with their temporaries and the
    per-slot list copy (about 58 bytes per device and grid point measured; 64 counted) and the per-cell
    tables (200 bytes a cell). ``record``: the run record and its metric series over ``sim.slots``
    (96 bytes a slot, 24 per UAV and slot) and the UAV entities (4 kB each). ``joint``: the
    forward-algorithm and Bayes predictors' tables over the 2^K joint event states
    (``prediction/joint.py``, ``fa_table``: (8K + 64) bytes per state and device). ``lstm``: the lstm
    predictor's training activity and its tensors (48 bytes per slot and device).
    """
    return {
        "power": cells * cells * (64 * devices + 200),
        "record": slots * (96 + 24 * uavs) + 4096 * uavs,
        "joint": (1 << events) * devices * (8 * events + 64) if events < 64 else math.inf,
        "lstm": lstm_slots * devices * 48,
    }


_LIMIT = f"over the {MEMORY_BUDGET / 2**30:g} GiB limit of one table"


def joint_table_error(devices: int, events: int) -> str | None:
    """The error line of a forward-algorithm / Bayes table over :data:`MEMORY_BUDGET`, else ``None``."""
    need = table_bytes(devices, 0, events, 0, 0, 0)["joint"]
    if need <= MEMORY_BUDGET:
        return None
    fits = [j for j in range(1, 64) if table_bytes(devices, 0, j, 0, 0, 0)["joint"] <= MEMORY_BUDGET]
    size = _gib(need) if math.isfinite(need) else "more than 2^64 bytes"
    return (f"events.count: {events} events have 2^{events} joint states; the fa and bayes predictors' tables "
            f"for {devices} devices need about {size}, {_LIMIT}; at most {max(fits, default=0)} events with "
            f"devices.count = {devices}, or another predictor")


def lstm_table_error(slots: int, devices: int) -> str | None:
    """The error line of an lstm training set over :data:`MEMORY_BUDGET`, else ``None``."""
    need = table_bytes(devices, 0, 0, 0, 0, slots)["lstm"]
    if need <= MEMORY_BUDGET:
        return None
    return (f"observation.lstm_train_slots: {slots} slots x {devices} devices of lstm training activity take "
            f"about {_gib(need)}, {_LIMIT}; at most {MEMORY_BUDGET // (48 * devices)} slots with "
            f"devices.count = {devices}")


def record_error(slots: int, uavs: int) -> str | None:
    """What is wrong with a run of ``slots`` slots of ``uavs`` UAVs whose record is over
    :data:`MEMORY_BUDGET` (no field path: the caller names its own), else ``None``."""
    need = table_bytes(0, 0, 0, uavs, slots, 0)["record"]
    if need <= MEMORY_BUDGET:
        return None
    most = max(0, (MEMORY_BUDGET - 4096 * uavs) // (96 + 24 * uavs))
    return (f"a run of {slots} slots with {uavs} UAVs records about {_gib(need)}, {_LIMIT}; at most {most} "
            f"slots with uav.count = {uavs}")


def _check_memory(c: checks.Report, sc: Any) -> None:
    """The world's and the run record's tables fit :data:`MEMORY_BUDGET`, and so do the predictor's when
    ``observation.predictor`` builds one (the predictors check their own tables whoever names them)."""
    d, n, k, u = sc.devices.count, sc.grid.cells, sc.events.count, sc.uav.count
    slots, lstm = sc.sim.slots, sc.observation.lstm_train_slots
    need = table_bytes(d, n, k, u, slots, lstm)
    if need["power"] > MEMORY_BUDGET:
        if table_bytes(1, n, k, u, slots, lstm)["power"] > MEMORY_BUDGET:
            most = math.isqrt(MEMORY_BUDGET // (64 + 200))
            c.err("grid.cells", f"a {n} x {n} grid needs about {_gib(need['power'])} for its power tables even "
                                f"with one device, {_LIMIT}; at most {most} cells a side")
        else:
            most = (MEMORY_BUDGET // (n * n) - 200) // 64
            c.err("devices.count", f"{d} devices x {n * n} grid points (grid.cells = {n}) need about "
                                   f"{_gib(need['power'])} for the transmit-power tables, {_LIMIT}; at most "
                                   f"{most} devices on this grid, or a smaller grid.cells")
    line = record_error(slots, u)
    if line:
        c.err("sim.slots", line)
    pred = sc.observation.predictor
    line = joint_table_error(d, k) if pred in ("fa", "bayes") else lstm_table_error(lstm, d) if pred == "lstm" else None
    if line:
        path, _, msg = line.partition(": ")
        c.err(path, msg)


def _check_battery(c: checks.Report, sc: Any) -> None:
    """The battery must at least carry a UAV from the far corner of the grid home (costs in floats first,
    so no cost is converted to an integer before it is known to be small)."""
    from desim_uav.model.energy import slot_energy

    g, u = sc.grid, sc.uav
    e = slot_energy(sc)
    worst = float(e.relay.max()) + max(e.fly, e.hover)
    if not math.isfinite(worst):
        c.err("uav.battery_j", "the energy of one slot overflows 64-bit floating point; lower "
                               "uav.battery_quanta / uav.battery_j or the channel's noise and packet size")
        return
    fly = math.ceil(e.fly)
    need = (g.cells - 1) * fly + math.ceil(worst) + fly  # the farthest cell from its nearest corner
    if u.battery_quanta < need:
        c.err(
            "uav.battery_j",
            f"a full battery ({u.battery_j:g} J = {u.battery_quanta} quanta) cannot cover one slot "
            f"of service plus the trip home from the grid centre ({need} quanta); raise it to at "
            f"least {need * u.battery_j / u.battery_quanta:g} J",
        )


def validate_scenario(sc: Any) -> None:
    """Raise :class:`ScenarioError` listing every problem of ``sc``; return ``None`` if valid."""
    c = checks.walk(sc)  # every field's declared rule
    if not isinstance(sc.name, str):
        c.err("name", f"expected a string, got {show_value(sc.name)}")
    if not checks.is_whole(sc.seed) or not 0 <= sc.seed <= checks.MAX_SEED:
        c.err("seed", f"must be a whole number >= 0 and <= 2^63 - 1 (a 64-bit seed), got {show_value(sc.seed)}")
    ok = c.ok

    g, u, d, e = sc.grid, sc.uav, sc.devices, sc.events
    grid_ok, dev_ok, k_ok = ok["grid.cells"], ok["devices.count"], ok["events.count"]
    if ok["aoi.initial"] and ok["aoi.a_max"] and sc.aoi.initial > sc.aoi.a_max:
        c.err("aoi.initial", f"must be <= aoi.a_max ({sc.aoi.a_max}), got {sc.aoi.initial}")
    if ok["sim.warmup"] and ok["sim.slots"] and sc.sim.warmup >= sc.sim.slots:
        c.err("sim.warmup", f"must be < sim.slots ({sc.sim.slots}), got {sc.sim.warmup}")
    if ok["channel.packet_bits"] and ok["channel.bandwidth_hz"]:
        ratio, (lo, hi) = sc.channel.packet_bits / sc.channel.bandwidth_hz, BITS_PER_HZ
        if not lo <= ratio <= hi:
            c.err("channel.packet_bits", f"packet_bits / bandwidth_hz = {ratio:.3g} bits per Hz; it must lie in "
                                         f"[{lo:g}, {hi:g}] (2^(M/B) - 1 is the SNR a packet needs); change "
                                         "channel.packet_bits or channel.bandwidth_hz")

    half = (g.cells - 1) / 2 * g.spacing_m if grid_ok and ok["grid.spacing_m"] else math.inf

    # positions
    if isinstance(d.positions, str):
        c.check("devices.positions", _choices("uniform"), d.positions)
    elif dev_ok:
        _check_points(c, "devices.positions", d.positions, d.count, "devices.count", half)
    if isinstance(u.start, str):
        c.check("uav.start", _choices("depots"), u.start)
    elif ok["uav.count"]:
        _check_points(c, "uav.start", u.start, u.count, "uav.count", half)

    # event chains
    for key in ("eps_on", "eps_off"):
        vals = getattr(e, key)
        path = f"events.{key}"
        if not isinstance(vals, (list, tuple)):
            c.err(path, f"expected a list of {show_value(e.count)} probabilities, got {show_value(vals)}")
            continue
        if k_ok and len(vals) != e.count:
            c.err(path, f"has {len(vals)} values but events.count is {e.count}")
        for i, v in enumerate(vals):
            c.check(f"{path}[{i}]", checks.PROBABILITY, v)
    if isinstance(e.eps_on, (list, tuple)) and isinstance(e.eps_off, (list, tuple)):
        for i, (a, b) in enumerate(zip(e.eps_on, e.eps_off, strict=False)):
            if checks.is_number(a) and checks.is_number(b) and a == 0 and b == 0:
                c.err(
                    f"events.eps_on[{i}]",
                    "eps_on and eps_off are both 0, so event "
                    f"{i} never moves and has no stationary distribution; make one of them > 0",
                )
    if e.holding in ("deterministic", "lognormal"):
        _check_holding(c, e)

    # activation matrix
    ls = e.link_strength
    if not isinstance(ls, (list, tuple)) or len(ls) != 2:
        c.err("events.link_strength", f"expected [low, high], two probabilities, got {show_value(ls)}")
    elif c.check("events.link_strength[0]", checks.PROBABILITY, ls[0]) & c.check("events.link_strength[1]", checks.PROBABILITY, ls[1]) and ls[0] > ls[1]:
        c.err("events.link_strength", f"low must be <= high, got {list(ls)}; swap them")
    act = e.activation
    if isinstance(act, str):
        c.check("events.activation", _choices(*ACTIVATION_GENERATORS), act)
    elif not isinstance(act, (list, tuple)):
        c.err("events.activation", f"expected a D x K list of lists or a generator name, got {show_value(act)}")
    else:
        if dev_ok and len(act) != d.count:
            c.err("events.activation", f"has {len(act)} rows but devices.count is {d.count}")
        for i, row in enumerate(act):
            rp = f"events.activation[{i}]"
            if not isinstance(row, (list, tuple)):
                c.err(rp, f"expected a list of {show_value(e.count)} probabilities, got {show_value(row)}")
                continue
            if k_ok and len(row) != e.count:
                c.err(rp, f"has {len(row)} columns but events.count is {e.count}")
            for j, v in enumerate(row):
                c.check(f"{rp}[{j}]", checks.PROBABILITY, v)

    # the tables' memory (only from sizes that are themselves valid), then the battery from the energy tables
    sizes = ("grid.cells", "devices.count", "events.count", "uav.count", "sim.slots", "observation.lstm_train_slots")
    if all(ok[s] for s in sizes):
        _check_memory(c, sc)
    if not c.errors:
        _check_battery(c, sc)
    if c.errors:
        raise ScenarioError(c.errors)
