import ctypes
import ctypes.util
import sys

import pytest
import torch

from tia.malloc import retain_freed_memory


class _Mallinfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                                      "fsmblks", "uordblks", "fordblks", "keepcost")]


def _mmapped_bytes() -> int:
    mallinfo2 = getattr(ctypes.CDLL(ctypes.util.find_library("c")), "mallinfo2", None)
    if mallinfo2 is None:
        pytest.skip("glibc before 2.33 has no mallinfo2")
    mallinfo2.restype = _Mallinfo2
    return mallinfo2().hblkhd


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_blocks_larger_than_glibcs_mmap_threshold_cap_come_from_the_heap():
    """At the DMC size most activations are over glibc's 32 MB cap: served by mmap, each came back
    as fresh pages whose first touch faults, every update."""
    assert retain_freed_memory() is True
    before = _mmapped_bytes()
    block = torch.ones(2**26)  # 256 MB
    assert _mmapped_bytes() - before < block.numel() * block.element_size()
