"""Keep freed memory for reuse: the learning step's large tensors then cost no page faults.

A learning step of the point-cloud policy allocates and frees activations of tens of
megabytes. glibc serves blocks that large with a fresh ``mmap`` each time and returns them
with ``munmap``, so every step touches new pages: on this project's 2-core machine a
128-sample step took 222 ms that way and 148 ms with the heap kept (the same arithmetic).
:func:`keep_freed_memory` tells glibc's allocator to serve every block from its heap and
not to give freed memory back to the system: the process then holds on to its peak
memory instead of returning it (a training run held some 650 MB, measured).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools

#: ``mallopt`` parameters of glibc's ``<malloc.h>``.
_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4
#: Freed memory at the heap's top beyond this is returned to the system, bytes.
TRIM_THRESHOLD = 1 << 30


@functools.cache
def keep_freed_memory() -> bool:
    """Make glibc's ``malloc`` reuse freed memory for large blocks; once per process.

    Returns:
        Whether the allocator took the settings (False where the C library is not glibc).
    """
    name = ctypes.util.find_library("c")
    if name is None:
        return False
    try:
        mallopt = ctypes.CDLL(name).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    return bool(mallopt(_M_MMAP_MAX, 0)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
