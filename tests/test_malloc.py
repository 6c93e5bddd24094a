import sys

import pytest

from tia.malloc import retain_freed_memory


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_glibc_accepts_the_allocator_settings():
    assert retain_freed_memory() is True
