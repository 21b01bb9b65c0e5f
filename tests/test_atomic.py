"""desim_uav.atomic: whole files or nothing, and no shared temporary name between writers."""

from __future__ import annotations

import threading

import pytest

from desim_uav.atomic import atomic_path, atomic_write_text


def test_write_replaces_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "sub" / "a.json"
    atomic_write_text(target, "one\n")
    atomic_write_text(target, "two\n")
    assert target.read_text() == "two\n"
    assert sorted(p.name for p in target.parent.iterdir()) == ["a.json"]


def test_failure_keeps_the_old_file_and_removes_the_temporary(tmp_path):
    target = tmp_path / "a.txt"
    atomic_write_text(target, "good")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed mid-write")
    assert target.read_text() == "good"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_two_writers_of_one_target_get_their_own_temporaries(tmp_path):
    """Two `compare` runs into one folder once raced on one fixed temporary name (FileNotFoundError)."""
    target = tmp_path / "compare.json"
    inside, go = threading.Barrier(3), threading.Event()  # the two writers and this thread
    temps, errors = [], []

    def writer(text):
        try:
            with atomic_path(target) as tmp:
                temps.append(tmp)
                tmp.write_text(text)
                inside.wait(5)  # both are between 'write' and 'rename'
                go.wait(5)
        except BaseException as exc:  # pragma: no cover - the failure being tested for
            errors.append(exc)

    threads = [threading.Thread(target=writer, args=(t,)) for t in ("x" * 1000, "y" * 1000)]
    for t in threads:
        t.start()
    inside.wait(5)
    go.set()
    for t in threads:
        t.join(5)
    assert not errors
    assert temps[0] != temps[1]
    assert target.read_text() in ("x" * 1000, "y" * 1000)
    assert [p.name for p in tmp_path.iterdir()] == ["compare.json"]


def test_files_get_the_mode_a_plain_open_would_give(tmp_path):
    import os

    umask = os.umask(0)
    os.umask(umask)
    atomic_write_text(tmp_path / "a.csv", "x")
    (tmp_path / "b.csv").write_text("x")
    assert (tmp_path / "a.csv").stat().st_mode & 0o777 == (tmp_path / "b.csv").stat().st_mode & 0o777 == 0o666 & ~umask


def test_suffix_is_kept_for_writers_that_pick_a_format_by_name(tmp_path):
    with atomic_path(tmp_path / "a.gif", suffix=".tmp.gif") as tmp:
        assert tmp.name.endswith(".tmp.gif") and tmp.parent == tmp_path
        tmp.write_bytes(b"GIF89a")
    assert (tmp_path / "a.gif").read_bytes() == b"GIF89a"


@pytest.fixture
def sigint_raises():
    """SIGINT raises KeyboardInterrupt here, however the suite was started (a background job ignores it)."""
    import signal

    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def test_ctrl_c_during_a_write_lands_after_the_file_is_whole(tmp_path, sigint_raises):
    """SIGINT half-way through np.savez would leave zipfile raising ValueError instead of the interrupt."""
    import signal

    import numpy as np

    from desim_uav.recorder import atomic_savez

    class Bomb:  # an array-like whose conversion, inside np.savez, signals this process
        def __array__(self, dtype=None, copy=None):
            signal.raise_signal(signal.SIGINT)
            return np.arange(3)

    target = tmp_path / "run.npz"
    with pytest.raises(KeyboardInterrupt):
        atomic_savez(target, {"a": np.zeros(2), "b": Bomb()})
    with np.load(target) as z:  # written whole, then interrupted
        assert z["b"].tolist() == [0, 1, 2]
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]


def test_an_unheld_writer_is_interrupted_where_it_is_and_leaves_no_temporary(tmp_path, sigint_raises):
    import signal

    with pytest.raises(KeyboardInterrupt), atomic_path(tmp_path / "a.gif", hold_signals=False) as tmp:
        tmp.write_text("half")
        signal.raise_signal(signal.SIGINT)
        tmp.write_text("never")  # pragma: no cover - the interrupt lands on the line above
    assert list(tmp_path.iterdir()) == []
