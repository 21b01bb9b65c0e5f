"""Atomic file writes: write to a uniquely named temporary file beside the target, then rename.

A reader (or a killed writer) never sees half a file, and two processes that
write the same target at once (two ``compare`` runs into one default folder)
each rename a whole file of their own instead of racing on one temporary name.
The temporary file is created inside the block that removes it, so Ctrl+C at
any moment leaves either the old file or the new one, and no temporary. In
the main thread, SIGINT and SIGTERM are held while the file is written and
renamed, and delivered right after (:func:`signals_held`): a writer stopped
half-way can raise something else than the interrupt (``zipfile`` does, from
``np.savez``), which would turn a clean stop into a traceback.
"""

from __future__ import annotations

import os
import re
import secrets
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from pathlib import Path

#: the names :func:`atomic_path` gives its temporary files: ``.<target name>.<16 hex digits><suffix>``
TEMPORARY = re.compile(r"^\..+\.[0-9a-f]{16}(\.tmp(\.[A-Za-z0-9]+)?)$")


def is_temporary(name: str) -> bool:
    """Whether ``name`` is a temporary file of :func:`atomic_path` (left only by a killed writer)."""
    return TEMPORARY.match(name) is not None


@contextmanager
def signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the block ends, then reach their handlers as usual.

    Only signals with a Python handler are held (an ignored one stays ignored, a
    default one still ends the process); outside the main thread this does nothing.
    The interpreter's own wake-up (``signal.set_wakeup_fd``) still hears them at once.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[tuple[int, object]] = []
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    mine = {s: h for s, h in previous.items() if callable(h)}
    for s in mine:
        signal.signal(s, lambda signum, frame: held.append((signum, frame)))
    try:
        yield
    finally:
        for s, h in mine.items():
            signal.signal(s, h)
        if held:
            signum, frame = held[0]
            mine[signum](signum, frame)


@contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp", fsync: bool = False, hold_signals: bool = True) -> Iterator[Path]:
    """Yield a fresh temporary path in ``path``'s folder; rename it onto ``path`` on success.

    The body writes the temporary file by name (``suffix`` lets writers that
    pick a format by extension, such as Pillow, see the right one). On any
    exception, KeyboardInterrupt included, the temporary file is removed and
    ``path`` is left as it was. ``fsync`` flushes the file to disk before the
    rename (checkpoints). The file gets the mode a plain ``open()`` would give.
    ``hold_signals`` (default) holds SIGINT and SIGTERM until the file is in place
    (:func:`signals_held`); a writer that may take long (an animation) passes False.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{secrets.token_hex(8)}{suffix}"
    with signals_held() if hold_signals else nullcontext():
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))  # the umask applies
            yield tmp
            if fsync:
                with open(tmp, "rb") as fh:
                    os.fsync(fh.fileno())
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise



def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically; returns the path."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
    return path


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
    return path
