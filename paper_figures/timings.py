"""Each script's wall time in a run, kept in ``OUT/timings.json`` (several processes may share OUT).

``{name: {"started": epoch s, "finished": epoch s, "wall_s": s, "pid": int, "profile": str, "cpus": int}}``,
one entry per script, the last run of each. :func:`wall_time` reads back the
whole set's wall time: from the first start to the last finish when the
scripts ran in one sitting (the processes' spans overlap or follow each other
closely), else the sum of the scripts' own times.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from desim_uav.atomic import atomic_write_text

FILE = "timings.json"
#: a pause longer than this between one script's end and the next start splits the run into sittings (s)
GAP_S = 120.0


def record(out_dir: Path, name: str, started: float, finished: float, profile: str) -> None:
    """Add or replace ``name``'s entry, under a file lock (two figure processes may finish at once)."""
    import fcntl

    path = Path(out_dir) / FILE
    with (Path(out_dir) / (FILE + ".lock")).open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        data = json.loads(path.read_text()) if path.exists() else {}
        data[name] = {"started": round(started, 3), "finished": round(finished, 3),
                      "wall_s": round(finished - started, 3), "pid": os.getpid(), "profile": profile,
                      "cpus": os.cpu_count()}
        atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True) + "\n")


def load(out_dir: Path) -> dict:
    path = Path(out_dir) / FILE
    return json.loads(path.read_text()) if path.exists() else {}


def wall_time(entries: dict) -> tuple[float, list[tuple[list[str], float]], int]:
    """(seconds, [(scripts of one process in order, that process's span)], number of sittings)."""
    by_pid: dict[int, list[tuple[float, float, str]]] = {}
    for name, e in entries.items():
        by_pid.setdefault(e.get("pid", 0), []).append((e["started"], e["finished"], name))
    procs = []
    for runs in sorted(by_pid.values(), key=lambda r: -(max(f for _, f, _ in r) - min(s for s, _, _ in r))):
        runs.sort()
        procs.append(([n for _, _, n in runs], runs[-1][1] - runs[0][0]))
    spans = sorted((e["started"], e["finished"]) for e in entries.values())
    sittings, end = 1, spans[0][1]
    for start, finish in spans[1:]:
        if start > end + GAP_S:
            sittings += 1
        end = max(end, finish)
    if sittings == 1:
        return max(f for _, f in spans) - spans[0][0], procs, 1
    return sum(e["wall_s"] for e in entries.values()), procs, sittings
