"""A GIF of one run: UAV trajectories over the grid, devices coloured by AoI and marked by activity.

The input is a :class:`~desim_uav.recorder.RunRecord` made with
``simulate(..., full=True)`` or a trace dict from
:func:`desim_uav.recorder.load_trace`; both become :class:`RunFrames`, which
:func:`write_gif` draws with matplotlib's ``FuncAnimation`` and ``PillowWriter``.
Row t of every array is the state after slot t's actions (docs/FORMATS.md).
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from desim_uav.atomic import atomic_path  # noqa: E402
from desim_uav.errors import DesimError  # noqa: E402
from desim_uav.model.grid import cell_to_xy, depot_cells  # noqa: E402
from desim_uav.scenario import load_scenario  # noqa: E402

#: the UAV modes of ``RunRecord.arrays["mode"]``: marker and legend label
MODES = ((0, "o", "serving"), (1, "v", "flying home"), (2, "P", "charging"))
#: more frames than this and a GIF gets unwieldy (minutes to draw, tens of MB)
MAX_FRAMES = 1500


@dataclass(frozen=True)
class RunFrames:
    """What an animation needs, T slots, D devices, U UAVs.

    ``device_xy`` (D, 2) and ``uav_xy`` (T, U, 2) in metres from the BS;
    ``served`` (T, U) device or -1; ``active`` (T, D) W(t); ``aoi`` (T, D)
    A(t); ``mode`` (T, U) 0 serving, 1 flying home, 2 charging (all 0 when a
    trace lacks it); ``cells``, ``spacing_m`` the grid; ``a_max`` A_max.
    """

    device_xy: np.ndarray
    uav_xy: np.ndarray
    served: np.ndarray
    active: np.ndarray
    aoi: np.ndarray
    mode: np.ndarray
    cells: int
    spacing_m: float
    a_max: int
    label: str = ""

    @property
    def slots(self) -> int:
        return self.aoi.shape[0]

    @classmethod
    def from_record(cls, record: Any) -> RunFrames:
        """From a RunRecord of ``simulate(..., full=True)``."""
        if not record.full:
            raise DesimError("this run kept no per-device arrays; simulate it with full=True to animate it")
        tr = record.trace_arrays()
        m = record.meta
        return cls(
            tr["device_xy"], tr["uav_xy"], tr["served"], tr["W"].astype(bool), tr["A"],
            record.arrays["mode"], int(m["cells"]), float(m["spacing_m"]), int(m["a_max"]),
            f"{m['policy']} on {m['scenario']}, seed {m['seed']}",
        )

    @classmethod
    def from_trace(cls, trace: dict[str, np.ndarray], scenario: Any = None) -> RunFrames:
        """From a trace dict (:func:`~desim_uav.recorder.load_trace`).

        The grid and A_max come from the trace's ``scenario_toml`` (written by
        ``desim-uav trace``), else from ``scenario``.
        """
        missing = [k for k in ("device_xy", "uav_xy", "served", "W", "A") if k not in trace]
        if missing:
            raise DesimError(f"the trace lacks {', '.join(missing)}; write it with `desim-uav trace`")
        if "scenario_toml" in trace:
            sc = load_scenario(tomllib.loads(str(trace["scenario_toml"])))
        elif scenario is not None:
            sc = load_scenario(scenario)
        else:
            raise DesimError("the trace has no scenario_toml; give the scenario it was run on")
        served = np.asarray(trace["served"])
        mode = np.asarray(trace["mode"]) if "mode" in trace else np.zeros(served.shape, np.int8)
        label = str(trace["policy"]) if "policy" in trace else ""
        return cls(
            np.asarray(trace["device_xy"]), np.asarray(trace["uav_xy"]), served,
            np.asarray(trace["W"]).astype(bool), np.asarray(trace["A"]), mode,
            sc.grid.cells, sc.grid.spacing_m, sc.aoi.a_max, label,
        )


def frame_slots(slots: int, every: int = 1, max_frames: int = MAX_FRAMES) -> list[int]:
    """The slots drawn, 0, every, 2 every, ...; a clear error beyond ``max_frames``."""
    if every < 1:
        raise DesimError(f"every must be >= 1, got {every}")
    picked = list(range(0, slots, every))
    if len(picked) > max_frames:
        need = -(-slots // max_frames)
        raise DesimError(
            f"{len(picked)} frames exceed the limit of {max_frames}; pass --every {need} "
            f"(or fewer --slots) to draw every {need}-th slot"
        )
    return picked


#: above this many devices their AoI is shown by colour only, without number labels
LABEL_LIMIT = 30


def animation_figure(frames: RunFrames, trail: int = 8):
    """The figure and ``draw(t)``, which updates it to slot ``t`` and returns the changed artists (marked
    animated: a figure's full render leaves them out, :func:`write_gif` draws them over a kept background)."""
    f = frames
    half = (f.cells - 1) / 2.0 * f.spacing_m
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    fig.subplots_adjust(left=0.12, right=0.98, top=0.9, bottom=0.2)
    grid = cell_to_xy(np.stack(np.meshgrid(np.arange(f.cells), np.arange(f.cells)), -1).reshape(-1, 2), f.cells, f.spacing_m)
    ax.scatter(grid[:, 0], grid[:, 1], s=4, c="0.8", zorder=0)
    ax.scatter([0], [0], marker="^", s=140, c="k", zorder=2)
    depots = cell_to_xy(depot_cells(f.cells), f.cells, f.spacing_m)
    ax.scatter(depots[:, 0], depots[:, 1], marker="s", s=90, facecolors="none", edgecolors="k", zorder=2)
    devices = ax.scatter(
        f.device_xy[:, 0], f.device_xy[:, 1], s=110, c=f.aoi[0], cmap="viridis_r", vmin=1, vmax=f.a_max,
        edgecolors="0.6", linewidths=0.8, zorder=3,
    )
    fig.colorbar(devices, ax=ax, shrink=0.8, label="AoI $A_d(t)$")
    labelled = f.device_xy if len(f.device_xy) <= LABEL_LIMIT else np.zeros((0, 2))
    ages = [ax.text(x, y + 0.35 * f.spacing_m, "", ha="center", va="bottom", fontsize=6, zorder=4) for x, y in labelled]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    n_uavs = f.uav_xy.shape[1]
    trails = [ax.plot([], [], "-", color=colors[u % len(colors)], alpha=0.5, lw=1.5, zorder=4)[0] for u in range(n_uavs)]
    links = [ax.plot([], [], "--", color=colors[u % len(colors)], lw=1.0, zorder=4)[0] for u in range(n_uavs)]
    uav_marks = {
        m: ax.scatter(np.zeros(0), np.zeros(0), marker=mk, s=120, edgecolors="k", zorder=5) for m, mk, _ in MODES
    }
    pad = 0.8 * f.spacing_m
    ax.set_xlim(-half - pad, half + pad)
    ax.set_ylim(-half - pad, half + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    handles = [
        Line2D([], [], marker="^", ls="", color="k", label="BS"),
        Line2D([], [], marker="s", ls="", mfc="none", color="k", label="depot"),
        Line2D([], [], marker="o", ls="", mfc="0.9", mec="r", mew=2, label="active device"),
        Line2D([], [], marker="o", ls="", mfc="0.9", mec="0.6", label="silent device"),
    ] + [Line2D([], [], marker=mk, ls="", color="0.5", mec="k", label=f"UAV {name}") for _, mk, name in MODES]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=7, frameon=False)
    title = ax.set_title("")

    def draw(t: int):
        act = f.active[t]
        devices.set_array(f.aoi[t].astype(float))
        devices.set_edgecolors(np.where(act[:, None], [[1, 0, 0, 1]], [[0.6, 0.6, 0.6, 1]]))
        devices.set_linewidths(np.where(act, 2.0, 0.8))
        for txt, a in zip(ages, f.aoi[t].tolist(), strict=False):
            txt.set_text(str(a))
        xy = f.uav_xy[t]
        for m, _, _ in MODES:
            sel = np.flatnonzero(f.mode[t] == m)
            uav_marks[m].set_offsets(xy[sel] if sel.size else np.zeros((0, 2)))
            uav_marks[m].set_facecolors([colors[u % len(colors)] for u in sel])
        lo = max(0, t - trail)
        for u in range(n_uavs):
            trails[u].set_data(f.uav_xy[lo : t + 1, u, 0], f.uav_xy[lo : t + 1, u, 1])
            dev = int(f.served[t, u])
            if dev < 0:
                links[u].set_data([], [])
                continue
            # a UAV away recharging leaves its device to send straight to the BS (docs/MODEL.md#direct-to-bs)
            end = xy[u] if f.mode[t, u] == 0 else (0.0, 0.0)
            links[u].set_data([end[0], f.device_xy[dev, 0]], [end[1], f.device_xy[dev, 1]])
        head = f"{f.label}\n" if f.label else ""
        title.set_text(f"{head}slot {t}   mean AoI {f.aoi[t].mean():.2f}   active {int(act.sum())}/{act.size}")
        return [devices, title, *ages, *trails, *links, *uav_marks.values()]

    for artist in draw(0):
        artist.set_animated(True)
    return fig, draw


def animation(frames: RunFrames, every: int = 1, trail: int = 8, interval_ms: int = 125) -> FuncAnimation:
    """A matplotlib ``FuncAnimation`` of the run, for notebooks (``to_jshtml``) and custom writers."""
    fig, draw = animation_figure(frames, trail)
    return FuncAnimation(fig, draw, frames=frame_slots(frames.slots, every), interval=interval_ms, repeat=False)


def write_gif(
    frames: RunFrames,
    path: str | Path,
    *,
    fps: int = 8,
    every: int = 1,
    dpi: int = 80,
    trail: int = 8,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Draw every ``every``-th slot of ``frames`` into the GIF ``path``; return the path.

    The figure's static part (grid, BS, depots, colour bar, legend) is rendered
    once; each frame restores it and draws only the artists that change (blitting),
    then Pillow writes the frames to a temporary file in the same folder, which is
    renamed. ``progress`` receives (frames drawn, frames in all).
    """
    from PIL import Image

    if fps < 1:
        raise DesimError(f"fps must be >= 1, got {fps}")
    slots = frame_slots(frames.slots, every)
    path = Path(path)
    fig, draw = animation_figure(frames, trail)
    images = []
    try:
        fig.set_dpi(dpi)
        canvas = fig.canvas
        canvas.draw()  # everything but the animated artists
        background = canvas.copy_from_bbox(fig.bbox)
        for i, t in enumerate(slots):
            canvas.restore_region(background)
            for artist in draw(t):
                fig.draw_artist(artist)
            rgb = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba()).convert("RGB")
            images.append(rgb.quantize(256, method=Image.Quantize.FASTOCTREE))  # median cut: 10x the time
            if progress is not None:
                progress(i + 1, len(slots))
    finally:
        plt.close(fig)
    with atomic_path(path, suffix=".tmp.gif", hold_signals=False) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)
    return path
