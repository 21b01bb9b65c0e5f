"""``desim-uav animate`` and analysis.animation: a valid GIF with the expected frames, and clear errors."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from analysis import simulate
from analysis.animation import RunFrames, animation_figure, frame_slots, write_gif
from desim_cli.main import main
from desim_uav.errors import DesimError
from desim_uav.recorder import load_trace
from policies import make_policy


def gif_frames(path) -> int:
    with Image.open(path) as im:
        assert im.format == "GIF"
        return im.n_frames


def test_cli_writes_a_gif_with_one_frame_per_drawn_slot(tmp_path, capsys):
    out = tmp_path / "sub" / "run.gif"
    argv = ["animate", "-s", "paper", "-p", "tdma", "-n", "7", "--every", "2", "--dpi", "30", "--out", str(out)]
    assert main(argv + ["--no-progress"]) == 0
    assert gif_frames(out) == 4  # slots 0, 2, 4, 6
    assert "4 frames of 7 slots" in capsys.readouterr().out
    assert [p.name for p in out.parent.iterdir()] == ["run.gif"]  # no temporary file left


def test_trace_file_and_record_give_the_same_frames(tmp_path):
    # 100 slots of `paper` include a recharging trip: every UAV mode appears
    rec = simulate("paper", make_policy("random"), slots=100, seed=2, full=True)
    trace = load_trace(rec.write_trace(tmp_path / "t.npz"))
    a, b = RunFrames.from_record(rec), RunFrames.from_trace(trace)
    for key in ("device_xy", "uav_xy", "served", "active", "aoi", "mode"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    assert (a.cells, a.spacing_m, a.a_max) == (b.cells, b.spacing_m, b.a_max)
    assert set(np.unique(b.mode).tolist()) == {0, 1, 2}
    path = write_gif(b, tmp_path / "t.gif", every=40, dpi=30)
    assert gif_frames(path) == 3


def test_a_frame_shows_the_slot_it_is_drawn_for():
    rec = simulate("paper", make_policy("greedy"), slots=12, seed=1, full=True)
    frames = RunFrames.from_record(rec)
    fig, draw = animation_figure(frames, trail=3)
    artists = draw(9)
    devices, title = artists[0], artists[1]
    np.testing.assert_array_equal(devices.get_array(), frames.aoi[9])
    assert "slot 9" in title.get_text() and f"{frames.aoi[9].mean():.2f}" in title.get_text()
    # active devices get the red rim, silent ones grey
    red = np.all(devices.get_edgecolors()[:, :3] == [1, 0, 0], axis=1)
    np.testing.assert_array_equal(red, frames.active[9])
    fig.clf()


def test_frame_limit_names_the_fix():
    assert frame_slots(10, 3) == [0, 3, 6, 9]
    with pytest.raises(DesimError, match="pass --every 4"):
        frame_slots(6000, 1, max_frames=1500)


@pytest.mark.parametrize(
    "extra, words",
    [
        (["-s", "nosuch", "-p", "tdma"], "unknown scenario 'nosuch'"),
        (["-s", "paper", "-p", "nosuch"], "unknown policy 'nosuch'"),
        (["-s", "paper", "-p", "tdma", "--fps", "0"], "--fps: expected a whole number >= 1, got '0'"),
        (["-s", "paper", "-p", "tdma", "--every", "0"], "--every: expected a whole number >= 1"),
        (["-s", "paper", "-p", "tdma", "-n", "100000"], "exceed the limit of 1500; pass --every 67"),
        (["-s", "paper", "-p", "tdma", "--out", "/proc/forbidden/x.gif"], "cannot"),
        (["-s", "paper", "-p", "tdma", "--out", "{tmp}/x.png"], "expected a path ending in .gif"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, extra, words):
    argv = ["animate", "--out", str(tmp_path / "a.gif"), "--no-progress"] + [e.format(tmp=tmp_path) for e in extra]
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in err, err
    assert not any(tmp_path.glob("*.gif"))
