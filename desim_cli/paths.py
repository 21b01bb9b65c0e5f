"""Output paths, checked once and before any work: a command writes exactly where ``--out`` says, or refuses.

The checks create nothing (a refused command leaves no folder behind); the writers create the folders."""

from __future__ import annotations

import os
from pathlib import Path

from desim_uav.errors import DesimError


def out_file(text: str, suffix: str, flag: str = "--out") -> Path:
    """A file path ending in ``suffix`` (``.npz``, ``.gif``) whose folder exists or can be created."""
    path = Path(text)
    if path.is_dir():
        raise DesimError(f"{flag} {text!r} is a folder; give a file path such as {str(path / ('out' + suffix))!r}")
    if path.suffix.lower() != suffix:
        raise DesimError(f"{flag} {text!r}: expected a path ending in {suffix}")
    _writable(path.parent, flag)
    return path


def out_folder(text: str, flag: str = "--out") -> Path:
    """A folder that exists or can be created, and is writable; an existing file is refused."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise DesimError(f"{flag} {text!r} is a file; give a folder (new, or one this command wrote)")
    _writable(path, flag)
    return path


def _writable(folder: Path, flag: str) -> None:
    """``folder`` exists as a writable folder or can be created: the missing folders are made and removed
    again (a probe: pseudo file systems such as /proc refuse what permission bits allow)."""
    near = folder
    while not near.exists() and near != near.parent:
        near = near.parent
    if not near.is_dir():
        raise DesimError(f"{flag}: cannot create folder {str(folder)!r}: {str(near)!r} is a file; choose another path")
    if not os.access(near, os.W_OK | os.X_OK):
        raise DesimError(f"{flag}: cannot write into {str(near)!r}; choose a writable path")
    missing = [folder, *folder.parents][: len(folder.parents) - len(near.parents)][::-1]
    made = []
    try:
        for part in missing:
            part.mkdir()
            made.append(part)
    except OSError as exc:
        raise DesimError(f"{flag} {folder}: cannot create it ({exc.strerror}); choose a writable path") from None
    finally:
        for part in reversed(made):
            part.rmdir()
