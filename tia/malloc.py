"""Process-wide settings of glibc's allocator for training on CPU.

By default glibc serves large blocks with ``mmap`` and returns them to the system when freed, and
trims the heap eagerly. An update allocates and frees image-sized tensors dozens of times, so each
one came back as fresh pages whose first touch faults; in a virtual machine those faults made a
zero-fill of a 12 MB tensor cost 16 ms. Keeping freed blocks in the heap lets the next update reuse
them: 8-12 % more updates per second at the miniature's size (Intel Xeon, one thread). Raising the
mmap threshold keeps blocks only up to glibc's cap of 32 MB, and at the paper's DMC size (batches
of 50 x 50 frames of 64 x 64) most activations are larger (one of 2,500 x 26 x 30 x 30 floats is
234 MB): 1.3 M (Dreamer) and 2.4 M (TIA) page faults per update. So no block is served by ``mmap``
at all: the faults go to zero after the first updates, and a training step there takes 13.8
instead of 16.1 s (Dreamer) and 14.6 instead of 18.0 s (TIA) on a 2-core AMD EPYC, with the same
numbers bit for bit. The price is the process keeping its peak memory (at the DMC size 4.5 against
3.5 GiB for Dreamer, 4.7 against 3.5 for TIA).
"""

from __future__ import annotations

import ctypes
import ctypes.util

_M_TRIM_THRESHOLD, _M_MMAP_MAX = -1, -4


def retain_freed_memory() -> bool:
    """Serve every block from the heap (no ``mmap``) and never trim it; True where glibc accepted both
    settings (False elsewhere, e.g. macOS or musl, where this does nothing)."""
    name = ctypes.util.find_library("c")
    try:
        mallopt = ctypes.CDLL(name).mallopt
    except (OSError, AttributeError, TypeError):
        return False
    return bool(mallopt(_M_MMAP_MAX, 0)) and bool(mallopt(_M_TRIM_THRESHOLD, 2**31 - 1))
