"""Measuring what a run costs: peak memory of the current process."""

from __future__ import annotations

import resource


def peak_rss_mb() -> float:
    """Peak resident memory of this process (MB): Linux's VmHWM, else ``ru_maxrss``.

    VmHWM belongs to the address space, which ``execve`` replaces; getrusage's
    ru_maxrss survives fork + exec on Linux and would report the parent's peak,
    so it is only the fallback where /proc is missing.
    """
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
