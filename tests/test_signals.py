"""desim_cli.signals: SIGINT and SIGTERM stop a command cleanly, and a stuck clean-up cannot hold the exit."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from desim_cli.signals import Stopped, exit_code, stopping_on_signals

#: a command whose clean-up never ends unless the watchdog ends it
STUCK = """
import sys, threading
from desim_cli.signals import stopping_on_signals
with stopping_on_signals(outlive=True, grace_s={grace}):
    try:
        print("ready", flush=True)
        threading.Event().wait()
    except KeyboardInterrupt:
        print("cleaning", flush=True)
        threading.Event().wait()
"""
#: the interpreter with SIGINT at its default whatever this suite inherited (see tests/test_sweep.py)
DEFAULTS = "import signal\nfor s in (signal.SIGINT, signal.SIGTERM):\n    signal.signal(s, signal.SIG_DFL)\n"


def _start(grace: float) -> subprocess.Popen:
    code = f"import os, sys\n{DEFAULTS}os.execv(sys.executable, [sys.executable, '-c', {STUCK.format(grace=grace)!r}])"
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "ready\n"
    return proc


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_a_stuck_clean_up_is_ended_after_the_grace_period(sig):
    grace = 0.5
    proc = _start(grace)
    t0 = time.monotonic()
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    took = time.monotonic() - t0
    assert out == "cleaning\n"  # the clean-up ran: the signal became Stopped in the main thread
    assert proc.returncode == 128 + sig
    assert "stopped now" in err and "rerun the same command to resume" in err, err
    assert grace <= took < grace + 5.0  # the grace period, plus the interpreter's start-up share of a loaded machine


def test_a_second_signal_ends_the_clean_up_at_once():
    proc = _start(grace=30.0)
    proc.send_signal(signal.SIGINT)
    assert proc.stdout.readline() == "cleaning\n"
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=60)
    assert proc.returncode == 130 and time.monotonic() - t0 < 10.0  # far below the 30 s grace


@pytest.fixture
def python_defaults():
    """SIGINT and SIGTERM at Python's own handlers for the test, whatever an earlier test in this worker left
    (Ray's ``init`` installs a SIGTERM handler that outlives ``shutdown``); the process's are restored after."""
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    yield
    for s, h in saved.items():
        signal.signal(s, h)


def test_in_process_the_handlers_are_restored_and_the_code_follows_the_signal(python_defaults):
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with pytest.raises(Stopped) as info, stopping_on_signals():
        signal.raise_signal(signal.SIGTERM)
    assert info.value.signum == signal.SIGTERM and exit_code() == 143
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
    with stopping_on_signals():
        pass
    assert exit_code() == 130  # nothing received: Ctrl+C's code


def test_a_handler_another_library_installed_is_left_in_place(python_defaults):
    seen = []

    def theirs(signum, frame):
        seen.append(signum)

    signal.signal(signal.SIGTERM, theirs)
    with stopping_on_signals():
        assert signal.getsignal(signal.SIGTERM) is theirs
        signal.raise_signal(signal.SIGTERM)  # theirs runs; nothing is raised here
    assert seen == [signal.SIGTERM] and signal.getsignal(signal.SIGTERM) is theirs
