"""The results folder: where every stage instance keeps its output, its status and its lock.

    results/
      paper_reference.yaml     the paper's own numbers, each labelled with its place in the paper
      runs/<key>/              a training run (tia's run-directory contract)
      evals/<key>.json         one evaluation (a run's policy, or a scripted policy, on one env)
      status/<key>.json        the pipeline's record of a stage: state, error, Slurm job id
      logs/<key>.log           output of a local worker
      locks/<key>.lock         flock held while a stage instance runs (names its host and pid)
      <experiment>/            aggregates: long.csv (tidy), manifest.json (which runs fed them)
    paper_figs/<experiment>/   rendered tables (Markdown, LaTeX) and figures (PNG, PDF)

Runs and evaluations are keyed by content, so experiments that need the same run share it.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tia.rundir import atomic_write_json

@dataclass(frozen=True)
class Store:
    root: Path  # results/
    figures: Path  # paper_figs/

    @classmethod
    def at(cls, root: str | Path = "results", figures: str | Path = "paper_figs") -> "Store":
        return cls(Path(root), Path(figures))

    def run_dir(self, key: str) -> Path:
        return self.root / "runs" / key

    def eval_path(self, key: str) -> Path:
        return self.root / "evals" / f"{key}.json"

    def experiment_dir(self, name: str) -> Path:
        return self.root / name

    def figure_dir(self, name: str) -> Path:
        return self.figures / name

    def status_path(self, key: str) -> Path:
        """The pipeline's record of a stage instance: queued/running/done/failed, error, Slurm job."""
        return self.root / "status" / f"{key}.json"

    def lock_path(self, key: str) -> Path:
        return self.root / "locks" / f"{key}.lock"

    # ---- status --------------------------------------------------------------------------------
    def read_status(self, key: str) -> dict[str, Any]:
        path = self.status_path(key)
        return json.loads(path.read_text()) if path.exists() else {}

    def write_status(self, key: str, **values: Any) -> None:
        status = {**self.read_status(key), **values, "time": time.time()}
        atomic_write_json(self.status_path(key), status)


class Lock:
    """An exclusive lock on a stage instance: ``flock`` on a lock file, so the kernel releases it when
    its holder dies, even by ``kill -9``; a crashed pipeline never leaves a stage locked. The file
    names the holder (host, pid) for ``pipeline status``."""

    def __init__(self, path: Path):
        self.path = path
        self._fd: int | None = None

    def acquire(self) -> bool:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return False
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps({"host": socket.gethostname(), "pid": os.getpid(), "since": time.time()}).encode())
        self._fd = fd
        return True

    def is_held_elsewhere(self) -> bool:
        if self._fd is not None:
            return False
        if not self.path.exists():
            return False
        fd = os.open(self.path, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        finally:
            os.close(fd)
        return False

    def holder(self) -> dict[str, Any] | None:
        try:
            return json.loads(self.path.read_text() or "null")
        except (FileNotFoundError, json.JSONDecodeError):
            return None

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None
