"""Where a job's time goes: named phases of wall and CPU time (``hotspots run-chunk --timing``).

A :class:`Phases` recorder is made active for one job; code that does a phase's work runs it inside
``with phase(name):``, which costs nothing when no recorder is active.  The first phase, ``start-up``, runs
from the process's start (``/proc/self/stat``) to the recorder's creation: the interpreter and the import of
``pipeline.cli``.  CPU time is the process's user + system time of all its threads (``time.process_time``).
No imports beyond the standard library: the recorder must not change what it measures.
"""
from __future__ import annotations

import contextlib
import os
import time

_ACTIVE = None


def _since_process_start() -> float | None:
    """Wall seconds since this process started (Linux, 10 ms resolution), or None where unknown."""
    try:
        with open("/proc/self/stat") as fh:
            stat = fh.read()
        start_ticks = int(stat.rsplit(")", 1)[1].split()[19])  # field 22, starttime, counted from field 3
        return time.clock_gettime(time.CLOCK_BOOTTIME) - start_ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return None


class Phases:
    """Consecutive phases of one process: ``rows`` of (name, wall s, CPU s); ``extra`` holds measurements
    that are not part of the job (reported apart)."""

    def __init__(self):
        self.rows: list[tuple[str, float, float]] = []
        self.extra: dict[str, dict] = {}
        since = _since_process_start()
        self._wall0 = time.perf_counter()
        if since is not None:
            self.rows.append(("start-up", since, time.process_time()))

    @contextlib.contextmanager
    def phase(self, name: str):
        w0, c0 = time.perf_counter(), time.process_time()
        try:
            yield
        finally:
            self.rows.append((name, time.perf_counter() - w0, time.process_time() - c0))

    def total(self) -> tuple[float, float]:
        return sum(r[1] for r in self.rows), sum(r[2] for r in self.rows)

    def as_dict(self) -> dict:
        wall, cpu = self.total()
        # the phases of a name add up (a phase may be entered more than once)
        merged: dict[str, dict] = {}
        for name, w, c in self.rows:
            m = merged.setdefault(name, {"wall_s": 0.0, "cpu_s": 0.0})
            m["wall_s"] += w
            m["cpu_s"] += c
        return {"phases": merged, "wall_s": wall, "cpu_s": cpu, "extra": self.extra}

    def lines(self) -> list[str]:
        wall, cpu = self.total()
        out = [f"{'phase':<34} {'wall s':>8} {'CPU s':>8} {'% wall':>7}"]
        for name, m in self.as_dict()["phases"].items():
            out.append(f"{name:<34} {m['wall_s']:8.3f} {m['cpu_s']:8.3f} {100 * m['wall_s'] / wall:6.1f}%")
        out.append(f"{'total':<34} {wall:8.3f} {cpu:8.3f}")
        for name, m in self.extra.items():
            out.append(f"(not part of the job) {name}: " + ", ".join(f"{k} {v:.3f}" if isinstance(v, float)
                                                                     else f"{k} {v}" for k, v in m.items()))
        return out


def start() -> Phases:
    """Make a new recorder active for the rest of the process and return it."""
    global _ACTIVE
    _ACTIVE = Phases()
    return _ACTIVE


def active() -> Phases | None:
    return _ACTIVE


def phase(name: str):
    """``with phase("solve"):`` records into the active recorder; a no-op context without one."""
    return _ACTIVE.phase(name) if _ACTIVE is not None else contextlib.nullcontext()


@contextlib.contextmanager
def suspended():
    """Measurements that are not part of the job run without the active recorder."""
    global _ACTIVE
    saved, _ACTIVE = _ACTIVE, None
    try:
        yield
    finally:
        _ACTIVE = saved
