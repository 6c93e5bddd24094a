"""Skip aggregating and rendering an experiment whose inputs have not changed since its outputs were
written, so that ``pipeline figures`` (and the end of ``pipeline run``) on a finished experiment
answer at once instead of re-drawing every figure.

The stamp of an experiment (``paper_figs/<experiment>/.rendered.json``, not committed) records a
digest of everything its aggregates and figures are made from: the experiment's stages and their
files in the results folder (size and modification time), the aggregates themselves, the paper's
reference numbers and Table 2's lambdas, and the source of the aggregation and the renderers; and
a SHA-256 of every file it wrote. Any change to one of them, or a missing or edited output, renders
again.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import tia.config as config_module
from tia import lambdas
from tia.config import config_dir
from tia.rundir import DONE, MEDIA, METRICS, PROVENANCE, atomic_write_json

from pipeline import dag
from pipeline.experiments import Experiment
from pipeline.jobs import TRAIN
from pipeline.store import PAPER_REFERENCE, Store

STAMP = ".rendered.json"
AGGREGATES = ("long.csv", "summary.csv", "sources.json")
PACKAGE = Path(__file__).resolve().parent
#: The code whose output the stamp vouches for (the learner's config holds the methods' labels and colours;
#: the DMC env and its pixel-share measurement draw the random-policy pixel shares).
LEARNER = Path(config_module.__file__).parent
CODE = (PACKAGE / "aggregate.py", PACKAGE / "stats.py", *sorted((PACKAGE / "renderers").glob("*.py")),
        Path(config_module.__file__), Path(lambdas.__file__), LEARNER / "envs" / "dmc.py",
        LEARNER / "envs" / "pixel_share.py")


def _stat(path: Path) -> str:
    try:
        info = path.stat()
    except OSError:
        return f"{path}:-"
    return f"{path}:{info.st_size}:{info.st_mtime_ns}"


def _file_sha(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None


def inputs_digest(experiment: Experiment, store: Store) -> str:
    digest = hashlib.sha256(json.dumps({"name": experiment.output_name, "outputs": experiment.outputs,
                                        "description": experiment.description, "seeds": experiment.seeds,
                                        "overrides": experiment.overrides}, sort_keys=True).encode())
    for node in dag.build(experiment):
        digest.update(node.key.encode())
        if node.kind == TRAIN:
            run_dir = store.run_dir(node.key)
            paths = [run_dir / DONE, run_dir / METRICS, run_dir / PROVENANCE, *sorted((run_dir / MEDIA).glob("*"))]
        else:
            paths = [store.eval_path(node.key)]
        for path in paths:
            digest.update(_stat(path).encode())
    out = store.experiment_dir(experiment.output_name)
    for path in sorted(store.run_copies(experiment.output_name).glob(f"*/{MEDIA}/*")):
        digest.update(_stat(path).encode())
    for path in [*(out / name for name in AGGREGATES), PAPER_REFERENCE, config_dir() / "lambdas.yaml", *CODE]:
        digest.update(f"{path.name}:{_file_sha(path)}".encode())
    return digest.hexdigest()


def _stamp_path(experiment: Experiment, store: Store) -> Path:
    return store.figure_dir(experiment.output_name) / STAMP


def up_to_date(experiment: Experiment, store: Store) -> dict[str, Any] | None:
    """The stamp of the last rendering when nothing it depends on has changed since, else None."""
    try:
        stamp = json.loads(_stamp_path(experiment, store).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(stamp, dict) or stamp.get("inputs") != inputs_digest(experiment, store):
        return None
    outputs = stamp.get("outputs") or {}
    if any(_file_sha(Path(path)) != sha for path, sha in outputs.items()):
        return None
    return stamp


def record(experiment: Experiment, store: Store, written: list[Path], missing: list[str]) -> None:
    """Stamp what a rendering wrote (and which outputs it found no data for)."""
    path = _stamp_path(experiment, store)
    stamp = {"inputs": inputs_digest(experiment, store), "outputs": {str(p): _file_sha(p) for p in written},
             "missing": missing}
    try:
        atomic_write_json(path, stamp)
    except OSError:
        pass  # without a stamp the next call renders again: slower, never wrong
