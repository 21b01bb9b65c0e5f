"""One frame of the grid as an RGB array: the environments' ``render_mode="rgb_array"`` (and ``"human"``).

Drawn with numpy alone (no figure, a few hundred microseconds a frame), so
``gymnasium.wrappers.RecordVideo`` can record every step. A band under the grid
reads the slot and the devices' mean AoI (``t 12  AoI 7.40``). Legend: the BS is the
black square at the centre, the depots are grey squares at their corners,
devices are discs (green while active in the current slot, pale grey while
silent), UAVs are diamonds, one colour each, drawn hollow while away
(flying home or charging); a line joins each UAV to the device it served last.
North (+y) is up. ``render_mode="human"`` shows the same frames in a matplotlib
window (:class:`Window`), updated on every step.
"""

from __future__ import annotations

import numpy as np

#: the environments' render modes (``metadata["render_modes"]``)
RENDER_MODES = ["human", "rgb_array"]
#: pixels per grid cell
CELL_PX = 32
_BACKGROUND, _LINE = (255, 255, 255), (225, 225, 225)
_BS, _DEPOT = (20, 20, 20), (150, 150, 150)
_ACTIVE, _SILENT = (30, 160, 60), (205, 205, 205)
_UAVS = ((214, 39, 40), (31, 119, 180), (255, 127, 14), (148, 103, 189), (140, 86, 75), (227, 119, 194),
         (23, 190, 207), (188, 189, 34))


def check_render_mode(render_mode: str | None) -> str | None:
    """``render_mode`` if an environment here can render it (None: no rendering); ValueError otherwise."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode: expected None or one of {RENDER_MODES}, got {render_mode!r}")
    return render_mode


def _tile_masks(px: int) -> dict[str, np.ndarray]:
    y, x = np.mgrid[0:px, 0:px] + 0.5
    c = px / 2
    dist = np.abs(x - c) + np.abs(y - c)
    return {
        "disc": (x - c) ** 2 + (y - c) ** 2 <= (0.28 * px) ** 2,
        "square": (np.abs(x - c) <= 0.3 * px) & (np.abs(y - c) <= 0.3 * px),
        "depot": (np.abs(x - c) <= 0.42 * px) & (np.abs(y - c) <= 0.42 * px),
        "diamond": dist <= 0.45 * px,
        "ring": (dist <= 0.45 * px) & (dist >= 0.30 * px),
    }


_MASKS: dict[int, dict[str, np.ndarray]] = {}


def render_grid(cells: int, device_cell, depots, uav_cell, away, active=None, served=None,
                px: int = CELL_PX) -> np.ndarray:
    """The (cells * px, cells * px, 3) uint8 frame of one slot.

    ``device_cell`` (D, 2), ``depots`` (n, 2) and ``uav_cell`` (U, 2) are grid
    indices (x, y); ``away`` (U,) bools; ``active`` (D,) bools or None (all drawn
    silent); ``served`` (U,) device indices or -1.
    """
    masks = _MASKS.setdefault(px, _tile_masks(px))
    size = cells * px
    img = np.empty((size, size, 3), dtype=np.uint8)
    img[:] = _BACKGROUND
    img[::px, :] = _LINE
    img[:, ::px] = _LINE

    def tile(cell):
        x, y = int(cell[0]), int(cell[1])
        r0 = (cells - 1 - y) * px
        return img[r0 : r0 + px, x * px : x * px + px]

    def centre(cell) -> tuple[int, int]:
        return (cells - 1 - int(cell[1])) * px + px // 2, int(cell[0]) * px + px // 2

    for depot in np.asarray(depots).reshape(-1, 2):
        tile(depot)[masks["depot"]] = _DEPOT
    mid = (cells - 1) // 2
    tile((mid, mid))[masks["square"]] = _BS
    dev = np.asarray(device_cell).reshape(-1, 2)
    on = np.zeros(len(dev), bool) if active is None else np.asarray(active, bool)
    if served is not None:
        for u, d in enumerate(np.asarray(served).reshape(-1)):
            if 0 <= d < len(dev):
                _line(img, centre(uav_cell[u]), centre(dev[d]), _UAVS[u % len(_UAVS)])
    for d, cell in enumerate(dev):
        tile(cell)[masks["disc"]] = _ACTIVE if on[d] else _SILENT
    for u, cell in enumerate(np.asarray(uav_cell).reshape(-1, 2)):
        tile(cell)[masks["ring" if away[u] else "diamond"]] = _UAVS[u % len(_UAVS)]
    return img


#: a 3 x 5 pixel font for the band's text, one row of bits per line
_GLYPHS = {
    "0": (7, 5, 5, 5, 7), "1": (2, 6, 2, 2, 7), "2": (7, 1, 7, 4, 7), "3": (7, 1, 7, 1, 7), "4": (5, 5, 7, 1, 1),
    "5": (7, 4, 7, 1, 7), "6": (7, 4, 7, 5, 7), "7": (7, 1, 1, 1, 1), "8": (7, 5, 7, 5, 7), "9": (7, 5, 7, 1, 7),
    ".": (0, 0, 0, 0, 2), "-": (0, 0, 7, 0, 0), " ": (0, 0, 0, 0, 0), "t": (2, 7, 2, 2, 3), "A": (2, 5, 7, 5, 5),
    "o": (0, 7, 5, 5, 7), "I": (7, 2, 2, 2, 7),
}
_SCALE = 3
#: height in pixels of the text band under the grid
BAND_PX = 5 * _SCALE + 8


def text_band(text: str, width: int) -> np.ndarray:
    """A (BAND_PX, width, 3) uint8 strip with ``text`` (the characters of :data:`_GLYPHS`) in dark pixels."""
    band = np.full((BAND_PX, width, 3), _BACKGROUND, dtype=np.uint8)
    x = 4
    for ch in text:
        bits = np.array([[(row >> (2 - c)) & 1 for c in range(3)] for row in _GLYPHS[ch]], bool)
        glyph = np.kron(bits, np.ones((_SCALE, _SCALE), bool))
        if x + glyph.shape[1] > width:
            break
        band[4 : 4 + glyph.shape[0], x : x + glyph.shape[1]][glyph] = _BS
        x += 4 * _SCALE
    return band


def with_caption(img: np.ndarray, slot: int, mean_aoi: float) -> np.ndarray:
    """``img`` with the band ``t SLOT  AoI MEAN`` under it."""
    return np.concatenate([img, text_band(f"t {slot}  AoI {mean_aoi:.2f}", img.shape[1])])


class Window:
    """``render_mode="human"``: each frame shown in one matplotlib window, updated in place. On a backend
    without a display (Agg) the frames are drawn into an off-screen figure, so a run without a screen
    still works (and shows nothing)."""

    def __init__(self, fps: float):
        self.fps, self._fig, self._image = fps, None, None

    def show(self, frame: np.ndarray) -> None:
        import matplotlib.pyplot as plt

        if self._fig is None:
            self._fig, ax = plt.subplots(figsize=(frame.shape[1] / 80, frame.shape[0] / 80), dpi=80)
            ax.set_axis_off()
            self._image = ax.imshow(frame)
            self._fig.tight_layout(pad=0)
        else:
            self._image.set_data(frame)
        if plt.get_backend().lower() == "agg":
            self._fig.canvas.draw()
        else:
            plt.pause(1.0 / self.fps)

    def close(self) -> None:
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
            self._fig = self._image = None


def _line(img: np.ndarray, a: tuple[int, int], b: tuple[int, int], colour) -> None:
    n = max(abs(b[0] - a[0]), abs(b[1] - a[1]), 1)
    rows = np.linspace(a[0], b[0], n + 1).round().astype(int)
    cols = np.linspace(a[1], b[1], n + 1).round().astype(int)
    img[rows, cols] = colour
