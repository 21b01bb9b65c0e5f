"""Progress bars on stderr that never garble stdout or a non-terminal."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager


@contextmanager
def bars(labels: dict[str, str], enabled: bool = True) -> Iterator[Callable[[str, int, int], None] | None]:
    """Several bars at once, one per key of ``labels`` (key -> description), each drawn from its first report.

    Yields ``cb(key, done, total)``; or ``None`` (no bar at all) when disabled or when stderr is not a
    terminal, so piping or capturing output stays clean.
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

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=Console(stderr=True), transient=True) as bar:
        tasks: dict[str, int] = {}

        def update(key: str, done: int, total: int) -> None:
            if key not in tasks:
                tasks[key] = bar.add_task(labels.get(key, key), total=total)
            bar.update(tasks[key], completed=done, total=total)

        yield update


@contextmanager
def slot_progress(total: int, label: str, enabled: bool = True) -> Iterator[Callable[[int], None] | None]:
    """One bar: yields ``cb(done)`` that advances it to ``done`` of ``total`` (None as :func:`bars`)."""
    with bars({label: label}, enabled) as update:
        if update is None:
            yield None
            return
        update(label, 0, total)
        yield lambda done: update(label, done, total)
