"""Running the figure scripts: progress reports and bars, and each script's command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from desim_uav.errors import DesimError
from paper_figures.profiles import PROFILES, get_profile

#: ``progress(label, done, total)``: what long work reports, e.g. ("fig8: train fa", 2048, 30000)
Progress = Callable[[str, int, int], None]

#: the label of the whole set's bar (``desim-uav figures``)
OVERALL = "figures"

def report(progress: Progress | None, label: str, done: int, total: int) -> None:
    if progress is not None:
        progress(label, done, total)


@contextmanager
def progress_bars(enabled: bool = True) -> Iterator[Progress | None]:
    """A :data:`Progress` drawing one rich bar per label on stderr; None when disabled or not a terminal."""
    if not enabled or not sys.stderr.isatty():
        yield None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.progress import Progress as Bars

    with Bars(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
              TimeRemainingColumn(), console=Console(stderr=True)) as bars:
        tasks: dict[str, Any] = {}

        def update(label: str, done: int, total: int) -> None:
            if label not in tasks:
                tasks[label] = bars.add_task(label, total=total)
            # finished work leaves the display, so it shows the overall bar and what runs now
            bars.update(tasks[label], completed=done, total=total, visible=done < total or label == OVERALL)

        yield update


def script_main(name: str, run: Callable[..., list[Path]], argv: list[str] | None = None) -> int:
    """``python -m paper_figures.NAME --profile P --out DIR``: run one script, print the files written."""
    ap = argparse.ArgumentParser(prog=f"python -m paper_figures.{name}", description=(run.__doc__ or "").strip())
    ap.add_argument("--profile", choices=sorted(PROFILES), default="quick", help="smoke, quick or paper (default quick)")
    ap.add_argument("--out", required=True, help="output folder (agents are cached in OUT/agents)")
    ap.add_argument("--no-progress", action="store_true", help="never draw progress bars")
    args = ap.parse_args(argv)
    try:
        with progress_bars(not args.no_progress) as cb:
            files = run(get_profile(args.profile), Path(args.out), progress=cb)
    except DesimError as exc:
        for line in exc.lines():
            print(f"{name}: error: {line}", file=sys.stderr)
        return 2
    for f in files:
        print(f)
    return 0
