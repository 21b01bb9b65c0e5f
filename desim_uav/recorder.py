"""Per-slot records of a run, and the trace file (docs/FORMATS.md).

The controller writes one row per slot into preallocated arrays; nothing is
averaged here. ``desim_uav.metrics`` turns a :class:`RunRecord` into ergodic
metrics.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from desim_uav.atomic import atomic_path
from desim_uav.errors import DesimError

TRACE_KEYS = (
    "S",
    "W",
    "A",
    "served",
    "uav_xy",
    "battery",
    "tx_power_w",
    "device_xy",
    "eps_on",
    "eps_off",
    "activation",
)


@dataclass
class RunRecord:
    """Everything a run recorded. Slot t holds the state after that slot's actions.

    Always present (T slots, U UAVs):
        ``aoi_sum`` (T,) sum_d A_d(t); ``power_sum_w`` (T,) sum_d P_d(t) in W
        over the devices that transmitted; ``regret`` (T,) R(t);
        ``deliveries`` (T,); ``scheduled`` (T,) resources scheduled;
        ``active_count`` (T,) active devices; ``served`` (T, U) alpha per UAV
        or -1; ``uav_cell`` (T, U, 2); ``battery`` (T, U) quanta;
        ``mode`` (T, U) 0 service / 1 transit / 2 charging; ``cost`` (T, U)
        quanta paid; ``direct`` (T, U) True where the UAV's device sent
        straight to the BS.
    With ``full=True`` also: ``S`` (T, K), ``W`` (T, D), ``A`` (T, D),
    ``tx_power_w`` (T, D).
    """

    slots: int
    n_devices: int
    n_uavs: int
    n_events: int
    full: bool
    meta: dict[str, Any] = field(default_factory=dict)
    arrays: dict[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def allocate(cls, slots: int, d: int, u: int, k: int, full: bool) -> RunRecord:
        rec = cls(slots, d, u, k, full)
        z = np.zeros
        rec.arrays.update(
            aoi_sum=z(slots, np.int64),
            power_sum_w=z(slots),
            regret=z(slots, np.int32),
            deliveries=z(slots, np.int32),
            scheduled=z(slots, np.int32),
            active_count=z(slots, np.int32),
            served=np.full((slots, u), -1, np.int32),
            uav_cell=z((slots, u, 2), np.int16),
            battery=z((slots, u), np.int32),
            mode=z((slots, u), np.int8),
            cost=z((slots, u), np.int32),
            direct=z((slots, u), bool),
        )
        if full:
            rec.arrays.update(
                S=z((slots, k), np.int8),
                W=z((slots, d), np.int8),
                A=z((slots, d), np.int32),
                tx_power_w=z((slots, d)),
            )
        return rec

    def log(self) -> SlotLog:
        """A per-slot appender that fills this record's arrays when the run finishes."""
        return SlotLog(self)

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    # -- trace file ------------------------------------------------------------------
    def trace_arrays(self) -> dict[str, np.ndarray]:
        """The arrays of the trace format (docs/FORMATS.md)."""
        if not self.full:
            raise DesimError("this run kept no per-device arrays; run it with full=True to write a trace")
        a = self.arrays
        spacing = self.meta["spacing_m"]
        cells = self.meta["cells"]
        uav_xy = (a["uav_cell"].astype(float) - (cells - 1) / 2.0) * spacing
        return {
            "S": a["S"],
            "W": a["W"],
            "A": a["A"],
            "served": a["served"],
            "uav_xy": uav_xy,
            "battery": a["battery"],
            "tx_power_w": a["tx_power_w"],
            "device_xy": self.meta["device_xy"],
            "eps_on": self.meta["eps_on"],
            "eps_off": self.meta["eps_off"],
            "activation": self.meta["activation"],
        }

    def write_trace(self, path: str | Path) -> Path:
        """Write the trace ``.npz`` atomically (temporary file, then rename)."""
        arrays = self.trace_arrays()
        arrays["mode"] = self.arrays["mode"]
        arrays["seed"] = np.array(self.meta["seed"])
        arrays["policy"] = np.array(self.meta["policy"])
        arrays["scenario_toml"] = np.array(self.meta["scenario_toml"])
        return atomic_savez(path, arrays)


class SlotLog:
    """Plain-list appends in the hot loop; numpy arrays once, at :meth:`finish` (SimPy style)."""

    def __init__(self, record: RunRecord):
        self.record = record
        self.scalars: list[tuple] = []
        self.uav_rows: list[list[tuple]] = []
        self.full = record.full
        self.A: list[list[int]] = []
        self.W: list[list[bool]] = []
        self.S: list[tuple] = []
        self.tx: list[tuple[int, list[int], list[float]]] = []

    def slot(self, t, A, w, S, taken, delivered, powers, n_active, uav_rows, resources) -> None:
        """Log slot ``t``: AoI after the update, W(t), S(t), schedules, deliveries and UAV rows.

        ``resources`` is omega_t's pool: U, or the devices scheduled when idle
        UAVs are not regret (``reward.idle_regret``, docs/MODEL.md#idle-regret).

        ``A`` and ``w`` are kept by reference: the caller hands over fresh
        lists every slot and never modifies them afterwards.
        """
        n_taken = len(taken)
        n_deliv = len(delivered)
        # regret R(t) = min(omega, eta): resources that carried no packet vs active devices unserved
        self.scalars.append(
            (sum(A), sum(powers), min(resources - n_deliv, n_active - n_deliv), n_deliv, n_taken, n_active)
        )
        self.uav_rows.append(uav_rows)
        if self.full:
            self.A.append(A)
            self.W.append(w)
            self.S.append(S)
            if delivered:
                self.tx.append((t, delivered, powers))

    def finish(self) -> None:
        a = self.record.arrays
        n = len(self.scalars)
        if n:
            sc = np.array(self.scalars, dtype=float)
            for i, key in enumerate(
                ("aoi_sum", "power_sum_w", "regret", "deliveries", "scheduled", "active_count")
            ):
                a[key][:n] = sc[:, i]
            rows = np.array(self.uav_rows, dtype=np.int64)  # (T, U, 7)
            a["served"][:n] = rows[:, :, 0]
            a["uav_cell"][:n] = rows[:, :, 1:3]
            a["battery"][:n] = rows[:, :, 3]
            a["mode"][:n] = rows[:, :, 4]
            a["cost"][:n] = rows[:, :, 5]
            a["direct"][:n] = rows[:, :, 6].astype(bool)
        if self.full and n:
            a["A"][:n] = np.array(self.A)
            a["W"][:n] = np.array(self.W)
            a["S"][:n] = np.array(self.S)
            for t, devs, ps in self.tx:
                a["tx_power_w"][t, devs] = ps
        self.record.meta["slots_run"] = n


def trips_started(mode: np.ndarray) -> np.ndarray:
    """(U,) recharging trips begun in a (T, U) ``mode`` record.

    A trip begins where a UAV leaves service (mode 0) for transit (1), or for
    charging (2) when it is recalled at its depot; a UAV away in the first row
    counts as one trip begun.
    """
    away = np.asarray(mode) != 0
    if away.shape[0] == 0:
        return np.zeros(away.shape[1:], dtype=np.int64)
    return (away[1:] & ~away[:-1]).sum(axis=0) + away[0]


def atomic_savez(path: str | Path, arrays: dict[str, np.ndarray], compress: bool = True) -> Path:
    """``np.savez[_compressed]`` to a temporary file in the same folder, then ``os.replace``."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        (np.savez_compressed if compress else np.savez)(fh, **arrays)
    return path


def load_trace(path: str | Path, keys: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
    """Read a trace ``.npz`` (only ``keys``, if given); a clear error if it is missing or malformed."""
    p = Path(path)
    if not p.exists():
        raise DesimError(f"trace file {str(p)!r} does not exist; write one with `desim-uav trace`")
    try:
        with np.load(p, allow_pickle=False) as z:
            names = z.files if keys is None else [k for k in keys if k in z.files]
            data = {k: z[k] for k in names}
    except Exception as exc:  # zipfile / pickle / value errors all mean the same to a user
        raise DesimError(f"{p}: not a readable .npz trace ({exc.__class__.__name__})") from None
    missing = [k for k in (keys or ("S", "W")) if k not in data]
    if missing:
        raise DesimError(f"{p}: missing trace arrays {', '.join(missing)}; expected the format of `desim-uav trace`")
    return data
