"""Ctrl+C and SIGTERM on the command line: one clean stop, and an exit that never waits without bound.

Inside :func:`stopping_on_signals`, SIGINT and SIGTERM raise :class:`Stopped`
(a ``KeyboardInterrupt``) in the main thread, so every command's own clean-up
runs the same way for both: atomic writers drop their temporaries, a sweep
cancels its runs in flight and rewrites ``results.csv``. A watchdog thread
bounds that clean-up: :data:`GRACE_S` after the first signal, or at once on a
second one, it ends the process with ``128 + signal``. It hears the signal
through :func:`signal.set_wakeup_fd`, which the interpreter writes from its
C-level handler, so it starts counting even while the main thread is stuck in
a call that does not return to Python. Every file the commands write is
written atomically, so an exit forced by the watchdog loses at most the work
in flight.

Once the command has cleaned up, the console entry point leaves at once
(:func:`leave`) instead of through the interpreter's teardown.

A signal that was ignored when the process started (``nohup``, a background
job of a non-interactive shell) stays ignored: that is the caller's choice.
"""

from __future__ import annotations

import os
import signal
import socket
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

#: seconds from the first signal until the process is ended, whatever still runs
GRACE_S = 3.0

_received: list[int] = []


class Stopped(KeyboardInterrupt):
    """SIGINT or SIGTERM: ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def exit_code(default: int = signal.SIGINT) -> int:
    """``128 + signal`` of the first signal received (130 for SIGINT, 143 for SIGTERM)."""
    return 128 + (_received[0] if _received else int(default))


def stopped() -> bool:
    """Whether SIGINT or SIGTERM arrived in the last :func:`stopping_on_signals` block."""
    return bool(_received)


def leave(code: int) -> None:
    """End the process now with ``code``, stdout and stderr flushed: for a command that was stopped
    and has cleaned up (every file it writes is already whole), the interpreter's teardown adds
    nothing but time."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


def _handler(signum: int, frame) -> None:
    if _received:  # a second signal: the watchdog ends the process now; do not interrupt the clean-up
        return
    _received.append(signum)
    raise Stopped(signum)


def _watchdog(sock: socket.socket, grace_s: float, done: threading.Event) -> None:
    seen = 0
    while not done.is_set():
        try:
            sock.settimeout(grace_s if seen else None)
            data = sock.recv(16)
        except TimeoutError:
            break
        except OSError:
            return
        if not data:  # the context closed the socket: the command finished
            return
        seen += sum(1 for b in data if b in (signal.SIGINT, signal.SIGTERM))
        if seen > 1:
            break
    if done.is_set():
        return
    code = exit_code()
    os.write(2, f"desim-uav: still stopping {grace_s:g} s after the signal; stopped now "
                "(finished work is kept; rerun the same command to resume)\n".encode())
    os._exit(code)


@contextmanager
def stopping_on_signals(outlive: bool = False, grace_s: float = GRACE_S) -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM raise :class:`Stopped`; see the module docstring.

    ``outlive`` keeps the watchdog running after the block, through the
    interpreter's own exit (the console entry point: the exit, e.g. a process
    pool's shutdown, is what it bounds); otherwise it stops with the block.
    Outside the main thread this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _received.clear()
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    ours = [s for s, h in previous.items()
            if h is signal.default_int_handler or (s == signal.SIGTERM and h == signal.SIG_DFL)]
    if not ours:
        yield
        return
    reader, writer = socket.socketpair()
    writer.setblocking(False)
    done = threading.Event()
    old_fd = signal.set_wakeup_fd(writer.fileno(), warn_on_full_buffer=False)
    threading.Thread(target=_watchdog, args=(reader, grace_s, done), name="desim-uav-watchdog", daemon=True).start()
    for s in ours:
        signal.signal(s, _handler)
    try:
        yield
    finally:
        if not outlive:
            for s in ours:
                signal.signal(s, previous[s])
            signal.set_wakeup_fd(old_fd)
            done.set()
            writer.close()
            reader.close()
