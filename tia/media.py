"""Reconstruction dumps for the rendering figures (paper Figs. 4, 5, 12) and for evaluations.

A dump is an ``.npz`` with one uint8 array (B, T, H, W, 3) per panel: ``observation`` and, by
method, ``reconstruction`` (Dreamer) or ``joint``, ``task``, ``distractor``, ``mask``,
``distractor_only`` (TIA), and a ``.png`` of the same stem that shows them: per sequence one row
per panel, time left to right. Training writes ``media/recon_<env step>``, ``tia.evaluate
media=<n>`` writes ``evals/<evaluation>`` beside the evaluation's returns.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import torch

from tia.rundir import MEDIA, atomic_write_bytes

MEDIA_STEPS = 16  # steps per sequence of a dump, training's or an evaluation's


def to_uint8(name: str, images: torch.Tensor) -> np.ndarray:
    """Images in [-0.5, 0.5] (masks in [0, 1], one channel) -> uint8 RGB."""
    values = images.detach().float().cpu()
    values = values if name == "mask" else values + 0.5
    array = (values.clamp(0, 1) * 255).round().to(torch.uint8).numpy()
    return np.repeat(array, 3, -1) if array.shape[-1] == 1 else array


def contact_sheet(panels: dict[str, np.ndarray]) -> np.ndarray:
    """(rows * H, T * W, 3): for each sequence, one row per panel."""
    rows = [np.concatenate(list(panel[b]), axis=1) for b in range(len(next(iter(panels.values()))))
            for panel in panels.values()]
    return np.concatenate(rows, axis=0)


def training_dump(run_dir: Path, env_step: int) -> Path:
    """The stem of a training run's dump at ``env_step``."""
    return Path(run_dir) / MEDIA / f"recon_{env_step:08d}"


def write_reconstructions(stem: Path, panels: dict[str, torch.Tensor]) -> dict[str, np.ndarray]:
    """Write ``<stem>.npz`` and ``<stem>.png``; returns the uint8 panels (B, T, H, W, 3)."""
    from PIL import Image

    arrays = {name: to_uint8(name, images) for name, images in panels.items()}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    atomic_write_bytes(stem.with_suffix(".npz"), buffer.getvalue())
    png = io.BytesIO()
    Image.fromarray(contact_sheet(arrays)).save(png, format="PNG")
    atomic_write_bytes(stem.with_suffix(".png"), png.getvalue())
    return arrays
