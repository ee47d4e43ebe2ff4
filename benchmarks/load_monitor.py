"""How busy the machine was around a measurement (issue 17: refuse or mark contended timings).

``Monitor()`` at the start of a measurement, ``.stop()`` at its end, gives a dict with

- ``load_1min_start`` / ``load_1min_end``: the kernel's 1-minute load average (``os.getloadavg``);
  it lags by about a minute, so it is reported, not used to decide;
- ``other_cpu_s``: CPU seconds the whole machine spent busy (``/proc/stat``: user, nice,
  system, irq, softirq, steal over all CPUs) minus the CPU seconds of this process and of its
  children reaped during the measurement (``getrusage``: the process pools and workers the
  measurement waited for), i.e. what *other* work took from the cores while we measured;
- ``other_cores``: ``other_cpu_s`` / wall seconds, the mean number of cores other work held;
- ``contended``: ``other_cores >= CONTENDED_CORES`` (half a core). A contended figure is kept
  and marked, never passed off as a quiet one.

Children still running at ``stop`` (none in the suite: every pool is shut down first) would be
counted as "other" work, which errs on the side of marking a measurement contended.
"""

from __future__ import annotations

import os
import resource
import time
from pathlib import Path
from typing import Any

CONTENDED_CORES = 0.5  # mean cores held by other work over a measurement that marks it contended
_BUSY_FIELDS = (0, 1, 2, 5, 6, 7)  # user nice system [idle iowait] irq softirq steal (/proc/stat)


def machine_busy_s() -> float | None:
    """CPU seconds all CPUs have spent busy since boot (``/proc/stat``), or None off Linux."""
    try:
        first = Path("/proc/stat").read_text().splitlines()[0].split()
    except (OSError, IndexError):
        return None
    ticks = [int(x) for x in first[1:]]
    hz = os.sysconf("SC_CLK_TCK")
    return sum(ticks[i] for i in _BUSY_FIELDS if i < len(ticks)) / hz


def own_cpu_s() -> float:
    """CPU seconds of this process and of its reaped children (user + system)."""
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


class Monitor:
    """Load and other processes' CPU time over one measurement (see the module docstring)."""

    def __init__(self) -> None:
        self.load0 = os.getloadavg()[0]
        self.busy0, self.own0, self.t0 = machine_busy_s(), own_cpu_s(), time.perf_counter()

    def stop(self) -> dict[str, Any]:
        wall = time.perf_counter() - self.t0
        busy1, own1 = machine_busy_s(), own_cpu_s()
        out: dict[str, Any] = {"load_1min_start": self.load0, "load_1min_end": os.getloadavg()[0],
                               "wall_s": wall, "own_cpu_s": own1 - self.own0}  # fmt: skip
        if busy1 is None or self.busy0 is None or wall <= 0:
            out.update(other_cpu_s=None, other_cores=None, contended=None)
            return out
        other = max(0.0, (busy1 - self.busy0) - (own1 - self.own0))
        out.update(other_cpu_s=other, other_cores=other / wall, contended=bool(other / wall >= CONTENDED_CORES))
        return out


def measured(fn, *args, **kwargs) -> tuple[Any, dict[str, Any]]:
    """(fn(*args, **kwargs), the Monitor's record of the call)."""
    m = Monitor()
    out = fn(*args, **kwargs)
    return out, m.stop()


def mark(load: dict[str, Any] | None) -> str:
    """The markdown mark of a measurement: "" quiet, " (contended: other work held X cores)"."""
    if not load or not load.get("contended"):
        return ""
    return f" (contended: other work held {load['other_cores']:.2f} cores)"
