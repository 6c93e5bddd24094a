"""OpenGL settings for MuJoCo's renderer, applied before the first GL context exists.

Without a GPU, ``MUJOCO_GL=egl`` renders with Mesa's llvmpipe, which by default rasterises on one
thread per core. For frames of 32x32 or 64x64 pixels those threads cost more in hand-offs than they
save, and with one training job per core they compete with the jobs' own threads:
``LP_NUM_THREADS=0`` rasterises on the calling thread, with the same pixels. A value the user has
set is kept.
"""

from __future__ import annotations

import os


def configure() -> None:
    """Default to EGL (headless) and to single-threaded software rasterisation."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("LP_NUM_THREADS", "0")
