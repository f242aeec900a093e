"""Bounds on one planning call's time and memory, checked by every stage as it goes.

A symbolic planning call reads files, grounds, detects symmetries and searches. Each stage
calls :meth:`Limits.check` (or the cheaper :meth:`Limits.tick`) in its loops, so that a time
limit bounds the whole call and a memory ceiling stops a task that would exhaust memory
(grounding a scene of 200 boxes grows by tens of megabytes a second) before it does; the
stage then raises :class:`LimitReached`, which says which bound was reached and where.

Memory is the process's resident set size, read from ``/proc/self/statm`` on Linux and,
elsewhere, its peak resident size from ``getrusage``; where neither exists (Windows) the
memory ceiling is not checked.
"""

from __future__ import annotations

import os
import sys
import time

__all__ = ["DEFAULT_MAX_MEMORY_MB", "LimitReached", "Limits", "resident_bytes"]

#: ``atr-plan --symbolic``'s memory ceiling when ``--max-memory`` is not given, in MiB.
DEFAULT_MAX_MEMORY_MB = 4096
#: The memory is read at most this often, seconds (a read costs a few microseconds).
MEMORY_CHECK_INTERVAL = 0.01
#: :meth:`Limits.tick` checks the bounds once per this many calls (a power of two).
TICKS_PER_CHECK = 1024

_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


class LimitReached(Exception):
    """A planning call reached its time limit or its memory ceiling.

    Attributes:
        bound: ``"time"`` or ``"memory"``.
        stage: What the call was doing, e.g. ``"grounding"``.
        counters: A search's counters (``expanded``, ...) when it was reached in one.
    """

    def __init__(self, bound: str, stage: str, message: str) -> None:
        super().__init__(message)
        self.bound = bound
        self.stage = stage
        self.counters: dict[str, int] = {}


def resident_bytes() -> int | None:
    """Return the process's resident memory in bytes, or None where it cannot be read.

    Where the current size is not known (no ``/proc``), the peak size is returned.
    """
    try:
        fd = os.open("/proc/self/statm", os.O_RDONLY)
    except OSError:
        fd = None
    if fd is not None:
        try:
            return int(os.read(fd, 128).split()[1]) * _PAGE
        finally:
            os.close(fd)
    try:
        import resource
    except ImportError:
        return None
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak if sys.platform == "darwin" else peak * 1024


class Limits:
    """A deadline and a memory ceiling for one call; either may be None (no bound).

    Args:
        seconds: The time the call may take from now.
        max_memory_mb: The resident memory, in MiB, that the process may reach.
    """

    def __init__(self, seconds: float | None = None, max_memory_mb: float | None = None) -> None:
        self.seconds = seconds
        self.max_memory_mb = max_memory_mb
        self._deadline = None if seconds is None else time.perf_counter() + seconds
        self._max_bytes = None if max_memory_mb is None else int(max_memory_mb * 2**20)
        self._next_memory_check = 0.0
        self._ticks = 0

    def check(self, stage: str) -> None:
        """Raise :class:`LimitReached` if the deadline has passed or memory is above the ceiling.

        Args:
            stage: What the caller is doing, for the message (e.g. ``"grounding"``).
        """
        now = time.perf_counter()
        if self._deadline is not None and now > self._deadline:
            raise LimitReached("time", stage, f"the time limit of {self.seconds:g} s ran out "
                               f"during {stage}")
        if self._max_bytes is not None and now >= self._next_memory_check:
            self._next_memory_check = now + MEMORY_CHECK_INTERVAL
            used = resident_bytes()
            if used is not None and used > self._max_bytes:
                raise LimitReached("memory", stage, f"the memory limit of "
                                   f"{self.max_memory_mb:g} MB was reached during {stage} (the "
                                   f"process holds {used / 2**20:.0f} MB; --max-memory sets it)")

    def tick(self, stage: str) -> None:
        """Count one step of a loop and :meth:`check` once every ``TICKS_PER_CHECK`` steps."""
        self._ticks += 1
        if not self._ticks & (TICKS_PER_CHECK - 1):
            self.check(stage)

    def remaining(self) -> float | None:
        """Return the seconds left before the deadline (None without one, at least 0)."""
        if self._deadline is None:
            return None
        return max(self._deadline - time.perf_counter(), 0.0)


#: No bounds: what a call gets when its caller gives none.
UNLIMITED = Limits()
