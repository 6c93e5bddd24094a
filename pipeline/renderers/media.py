"""Reconstruction figures (Figs. 4, 5, 12) from the runs' media dumps (tia's ``media/recon_*.npz``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pipeline.aggregate import media
from pipeline.experiments import Run
from pipeline.renderers import Context, register
from pipeline.renderers.common import policy_label, pyplot, save_figure

PANELS = {"dreamer": [("observation", "observation"), ("reconstruction", "reconstruction")],
          "tia": [("observation", "observation"), ("joint", "joint"), ("task", "task model"),
                  ("distractor", "distractor model"), ("mask", "mask"), ("distractor_only", "distractor-only")]}
PANELS.update(dreamerv2=PANELS["dreamer"], tia_v2=PANELS["tia"])  # the V2 world models dump the same panels
FRAMES = 6


def _cell_label(run: Run) -> str:
    """A TIA cell by its lambdas (the failure types of Fig. 12 differ in nothing else)."""
    labels = run.labels
    return f"{policy_label(labels['method'])} λ_Radv={labels['lambda_radv']:g}, λ_Os={labels['lambda_os']:g}"


def _media_runs(ctx: Context, per_cell: bool = False) -> list[tuple[str, Run, Path]]:
    """(row label, run, media file) of one finished run with media per method (Dreamer first),
    preferring the most distractors and the first seed; with ``per_cell``, one per TIA cell (Fig. 12)."""
    methods = list(PANELS) if not per_cell else ["tia", "tia_v2"]
    runs = sorted((r for r in ctx.experiment.runs if r.labels["method"] in methods),
                  key=lambda r: (methods.index(r.labels["method"]), -(r.labels.get("distractors") or 0), r.seed))
    chosen: dict[str, tuple[str, Run, Path]] = {}
    for run in runs:
        group = run.cell if per_cell else run.labels["method"]
        if group in chosen or run.key not in ctx.sources.get("runs", {}):
            continue
        path = media(ctx.experiment, ctx.store, run.key)
        if path is not None:
            chosen[group] = (_cell_label(run) if per_cell else policy_label(group), run, path)
    return list(chosen.values())


def reconstruction_figure(ctx: Context, paper_id: str, title: str, per_cell: bool = False) -> list[Path]:
    rows = [(name, run, path, key, label) for name, run, path in _media_runs(ctx, per_cell)
            for key, label in PANELS[run.labels["method"]]]
    fig, axes = pyplot().subplots(len(rows), FRAMES, figsize=(1.3 * FRAMES, 1.35 * len(rows)), squeeze=False)
    provenance: dict[str, Any] = {}
    for r, (name, run, path, key, label) in enumerate(rows):
        images = np.load(path)[key][0]  # (T, H, W, 3) of the first sequence
        for c in range(FRAMES):
            ax = axes[r][c]
            ax.imshow(images[min(c * max(1, len(images) // FRAMES), len(images) - 1)], interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
        axes[r][0].set_ylabel(f"{name}: {label}", fontsize=7, rotation=0, ha="right", va="center")
        provenance[f"{name}: {label}"] = {"run": run.key, "cell": run.cell, "seed": run.seed, "media": path.name}
    fig.suptitle(title + " (time left to right; each model shows its own replay sequence)", fontsize=8)
    fig.tight_layout()
    return save_figure(ctx, paper_id, fig, provenance)


for _id, _title, _per_cell, _needs in (
        ("fig5", "What Dreamer and TIA's task and distractor models reconstruct", False, "Dreamer/TIA runs"),
        ("fig12", "Reconstructions of TIA runs with different lambdas: success and failure types", True,
         "TIA runs (one per lambda setting)"),
        ("fig4", "Raw frame against TIA's task-model reconstruction", False, "Dreamer/TIA runs")):
    register(_id, _title, "figure", f"media/recon_*.npz of finished {_needs}",
             lambda ctx, _per_cell=_per_cell: bool(_media_runs(ctx, _per_cell)))(
        lambda ctx, _id=_id, _title=_title, _per_cell=_per_cell: reconstruction_figure(ctx, _id, _title, _per_cell))
