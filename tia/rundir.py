"""The run directory: a run's identity and everything a later stage reads from it.

Layout (the contract with the pipeline, see DESIGN.md)::

    config.yaml        resolved config (tia.config.Config); rerunning with it resumes the run
    provenance.json    code version, packages, machine, parameter counts, sessions, throughput
    metrics.jsonl      one JSON object per line; every line has "env_step" and "updates"
    checkpoints/latest.pt   weights, optimisers, RNG states, counters (taken at episode boundaries)
    replay/            training episodes, one .npz each
    media/             reconstructions (recon_<env step>.npz and .png)
    evals/             evaluations made later by tia.evaluate (<name>.json)
    DONE               written last: the run is complete

Every file is written to a temporary name in the same folder and renamed into place, so a crash
(even ``kill -9``) leaves either the old or the new file, never a truncated one.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import yaml

CONFIG = "config.yaml"
PROVENANCE = "provenance.json"
METRICS = "metrics.jsonl"
DONE = "DONE"
CHECKPOINT = Path("checkpoints") / "latest.pt"
_UMASK = os.umask(0)
os.umask(_UMASK)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)  # mkstemp creates 0600; a run's files are meant to be shared
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def atomic_write_json(path: str | Path, value: Any) -> None:
    atomic_write_text(path, json.dumps(value, indent=2, sort_keys=True, default=str) + "\n")


def atomic_torch_save(path: str | Path, value: Any) -> None:
    import torch

    buffer = io.BytesIO()
    torch.save(value, buffer)
    atomic_write_bytes(path, buffer.getvalue())


def read_metrics(run_dir: str | Path) -> list[dict[str, Any]]:
    """All metric lines of a run (empty list when it has none yet)."""
    path = Path(run_dir) / METRICS
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def write_metrics(run_dir: str | Path, lines: list[dict[str, Any]]) -> None:
    """Rewrite the whole metrics file atomically (a run logs a few hundred lines at most)."""
    atomic_write_text(Path(run_dir) / METRICS, "".join(json.dumps(line, sort_keys=True) + "\n" for line in lines))


def is_done(run_dir: str | Path) -> bool:
    return (Path(run_dir) / DONE).is_file()


def read_config(run_dir: str | Path) -> dict[str, Any]:
    path = Path(run_dir) / CONFIG
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist: {run_dir} is not a run directory")
    return yaml.safe_load(path.read_text())


def write_yaml(path: str | Path, value: dict[str, Any]) -> None:
    atomic_write_text(path, yaml.safe_dump(value, sort_keys=False))
