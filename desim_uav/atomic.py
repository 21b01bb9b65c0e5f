"""Atomic file writes: write to a uniquely named temporary file beside the target, then rename.

A reader (or a killed writer) never sees half a file, and two processes that
write the same target at once (two ``compare`` runs into one default folder)
each rename a whole file of their own instead of racing on one temporary name.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

_UMASK = os.umask(0)
os.umask(_UMASK)  # read once: the mode a plain open() would give (mkstemp's files are 0600)


@contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp", fsync: bool = False) -> Iterator[Path]:
    """Yield a fresh temporary path in ``path``'s folder; rename it onto ``path`` on success.

    The body writes the temporary file by name (``suffix`` lets writers that
    pick a format by extension, such as Pillow, see the right one). On an
    exception the temporary file is removed and ``path`` is left as it was.
    ``fsync`` flushes the file to disk before the rename (checkpoints).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)
        yield Path(tmp)
        if fsync:
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically; returns the path."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
    return path
