"""Process-wide settings of glibc's allocator for training on CPU.

By default glibc serves large blocks with ``mmap`` and returns them to the system when freed, and
trims the heap eagerly. An update allocates and frees image-sized tensors (a few MB each) dozens
of times, so each one came back as fresh pages whose first touch faults; in a virtual machine
those faults made a zero-fill of a 12 MB tensor cost 16 ms. Keeping freed blocks in the heap lets
the next update reuse them: 8-12 % more updates per second at the miniature's size (Intel Xeon,
one thread), at the price of the process keeping its peak memory.
"""

from __future__ import annotations

import ctypes
import ctypes.util

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
#: glibc's largest mmap threshold on 64-bit systems: blocks below it come from the heap.
_MMAP_THRESHOLD_MAX = 32 * 1024 * 1024


def retain_freed_memory() -> bool:
    """Serve blocks under 32 MB from the heap and never trim it; True where glibc accepted both
    settings (False elsewhere, e.g. macOS or musl, where this does nothing)."""
    name = ctypes.util.find_library("c")
    try:
        mallopt = ctypes.CDLL(name).mallopt
    except (OSError, AttributeError, TypeError):
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_MAX)) and bool(mallopt(_M_TRIM_THRESHOLD, 2**31 - 1))
