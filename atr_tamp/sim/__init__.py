"""The PyBullet tabletop world: objects, procedural task generation, perception, control.

PyBullet prints its build banner on the C-level standard error when it is first
imported; this package imports it first, with that stream pointed at the null device,
so that no command of atr-tamp prints it (real errors go to stderr as before).
"""

from __future__ import annotations

import ctypes
import os
import sys


def _import_pybullet_quietly() -> None:
    """Import PyBullet with file descriptor 2 on the null device (its banner, nothing else)."""
    if "pybullet" in sys.modules:
        return
    sys.stderr.flush()
    saved = os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        import pybullet  # noqa: F401 - imported for its side effect: the banner, silenced

        try:  # the C library's buffer, should stderr be buffered there
            ctypes.CDLL(None).fflush(None)
        except (OSError, AttributeError):  # pragma: no cover - no C library to flush
            pass
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


_import_pybullet_quietly()
