"""A progress bar on stderr that never garbles stdout or a non-terminal."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager


@contextmanager
def slot_progress(total: int, label: str, enabled: bool = True) -> Iterator[Callable[[int], None] | None]:
    """Yield a callback ``cb(done)`` that advances a bar to ``done`` of ``total`` slots.

    Yields ``None`` (no bar at all) when disabled or when stderr is not a terminal,
    so piping or capturing output stays clean.
    """
    if not enabled or not sys.stderr.isatty():
        yield None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:
        task = bar.add_task(label, total=total)
        yield lambda done: bar.update(task, completed=done)
