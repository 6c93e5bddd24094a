"""Reconstruction figures (Figs. 4, 5, 12) from the runs' media dumps (tia's ``media/recon_*.npz``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tia.rundir import MEDIA

from pipeline.renderers import Context, register
from pipeline.renderers.common import policy_label, pyplot, save_figure

PANELS = {"dreamer": [("observation", "observation"), ("reconstruction", "Dreamer reconstruction")],
          "tia": [("observation", "observation"), ("joint", "TIA joint"), ("task", "TIA task model"),
                  ("distractor", "TIA distractor model"), ("mask", "TIA mask"),
                  ("distractor_only", "TIA distractor-only")]}
FRAMES = 6


def latest_media(run_dir: Path) -> Path | None:
    files = sorted((run_dir / MEDIA).glob("recon_*.npz"))
    return files[-1] if files else None


def _media_runs(ctx: Context) -> dict[str, Any]:
    """One finished run per method that has media, preferring the most distractors / first task."""
    chosen: dict[str, Any] = {}
    for run in sorted(ctx.experiment.runs, key=lambda r: (-(r.labels.get("distractors") or 0), r.seed)):
        method = run.labels["method"]
        if method in PANELS and method not in chosen and run.key in ctx.sources.get("runs", {}):
            path = latest_media(ctx.store.run_dir(run.key))
            if path is not None:
                chosen[method] = (run, path)
    return chosen


def reconstruction_figure(ctx: Context, paper_id: str, title: str) -> list[Path]:
    chosen = _media_runs(ctx)
    rows = [(method, key, label) for method in ("dreamer", "tia") if method in chosen
            for key, label in PANELS[method]]
    fig, axes = pyplot().subplots(len(rows), FRAMES, figsize=(1.3 * FRAMES, 1.35 * len(rows)), squeeze=False)
    provenance: dict[str, Any] = {}
    for r, (method, key, label) in enumerate(rows):
        run, path = chosen[method]
        images = np.load(path)[key][0]  # (T, H, W, 3) of the first sequence
        for c in range(FRAMES):
            ax = axes[r][c]
            ax.imshow(images[min(c * max(1, len(images) // FRAMES), len(images) - 1)], interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
        axes[r][0].set_ylabel(label, fontsize=7, rotation=0, ha="right", va="center")
        provenance[f"{policy_label(method)} {label}"] = {"run": run.key, "cell": run.cell, "seed": run.seed,
                                                          "media": str(path)}
    fig.suptitle(title + " (time left to right; each model shows its own replay sequence)", fontsize=8)
    fig.tight_layout()
    return save_figure(ctx, paper_id, fig, provenance)


def _has_media(ctx: Context) -> bool:
    return bool(_media_runs(ctx))


for _id, _title in (("fig5", "What Dreamer and TIA's task and distractor models reconstruct"),
                    ("fig12", "Reconstructions of successful and failed TIA runs"),
                    ("fig4", "Raw frame against TIA's task-model reconstruction")):
    register(_id, _title, "figure", "media/recon_*.npz of finished Dreamer/TIA runs", _has_media)(
        lambda ctx, _id=_id, _title=_title: reconstruction_figure(ctx, _id, _title))
