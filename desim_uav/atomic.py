"""Atomic file writes: write to a uniquely named temporary file beside the target, then rename.

A reader (or a killed writer) never sees half a file, and two processes that
write the same target at once (two ``compare`` runs into one default folder)
each rename a whole file of their own instead of racing on one temporary name.
The temporary file is created inside the block that removes it, so Ctrl+C at
any moment leaves either the old file or the new one, and no temporary.
"""

from __future__ import annotations

import os
import re
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

#: the names :func:`atomic_path` gives its temporary files: ``.<target name>.<16 hex digits><suffix>``
TEMPORARY = re.compile(r"^\..+\.[0-9a-f]{16}(\.tmp(\.[A-Za-z0-9]+)?)$")


def is_temporary(name: str) -> bool:
    """Whether ``name`` is a temporary file of :func:`atomic_path` (left only by a killed writer)."""
    return TEMPORARY.match(name) is not None


@contextmanager
def atomic_path(path: str | Path, suffix: str = ".tmp", fsync: bool = False) -> Iterator[Path]:
    """Yield a fresh temporary path in ``path``'s folder; rename it onto ``path`` on success.

    The body writes the temporary file by name (``suffix`` lets writers that
    pick a format by extension, such as Pillow, see the right one). On any
    exception, KeyboardInterrupt included, the temporary file is removed and
    ``path`` is left as it was. ``fsync`` flushes the file to disk before the
    rename (checkpoints). The file gets the mode a plain ``open()`` would give.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{secrets.token_hex(8)}{suffix}"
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
