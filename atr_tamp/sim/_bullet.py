"""PyBullet, imported without its build banner.

PyBullet prints ``pybullet build time: ...`` on the C-level standard error when it is
first imported. Every module of ``atr_tamp.sim`` takes it from here, which imports it
once with that stream pointed at the null device, so that no command of atr-tamp prints
it (real errors go to stderr as before).
"""

from __future__ import annotations

import ctypes
import os
import sys


def _import_quietly():
    """Import PyBullet with file descriptor 2 on the null device; return the module."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    saved = os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        import pybullet as module

        try:  # the C library's buffer, should stderr be buffered there
            ctypes.CDLL(None).fflush(None)
        except (OSError, AttributeError):  # pragma: no cover - no C library to flush
            pass
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)
    return module


pybullet = _import_quietly()

__all__ = ["pybullet"]
