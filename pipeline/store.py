"""The results folder: where every stage instance keeps its output, its status and its lock.

    results/
      paper_reference.yaml     the paper's own numbers, each labelled with its place in the paper
      runs/<key>/              a training run (tia's run-directory contract)
      evals/<key>.json         one evaluation (a run's policy, or a scripted policy, on one env)
      status/<key>.json        the pipeline's record of a stage: state, error, Slurm job id
      logs/<key>.log           output of a local worker
      locks/<key>.lock         flock held while a stage instance runs (names its host and pid);
                               locks/render.<experiment>.lock while its aggregates and figures are written
      <experiment>/            aggregates: long.csv (tidy), manifest.json (which runs fed them),
                               runs/<key>/media/ (the reconstructions the figures show)
    paper_figs/<experiment>/   rendered tables (Markdown, LaTeX) and figures (PNG, PDF)

Runs and evaluations are keyed by content, so experiments that need the same run share it.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tia.config import is_number
from tia.rundir import atomic_write_json


def _paper_reference() -> Path:
    checkout = Path(__file__).resolve().parents[1] / "results" / "paper_reference.yaml"
    return checkout if checkout.is_file() else Path(__file__).resolve().parent / "reference" / "paper_reference.yaml"


#: The one file that holds the paper's numbers, each labelled with its place in the paper: the
#: checkout's, or the copy an installed wheel ships as pipeline/reference.
PAPER_REFERENCE = _paper_reference()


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

    def run_copies(self, name: str) -> Path:
        """The aggregates' copies of what the figures read from run directories (their media), per run key."""
        return self.experiment_dir(name) / "runs"

    def figure_dir(self, name: str) -> Path:
        return self.figures / name

    def status_path(self, key: str) -> Path:
        """The pipeline's record of a stage instance: queued/running/done/failed, error, Slurm job."""
        return self.root / "status" / f"{key}.json"

    def lock_path(self, key: str) -> Path:
        return self.root / "locks" / f"{key}.lock"

    def render_lock(self, name: str) -> "Lock":
        """Held while an experiment's aggregates and figures are written: two pipelines (or a run and
        ``pipeline figures``) on one results folder would otherwise delete each other's files midway."""
        return Lock(self.lock_path(f"render.{name}"))

    # ---- evaluations ---------------------------------------------------------------------------
    def eval_problem(self, key: str) -> str | None:
        """Why the stored evaluation cannot be used ("missing", or what is wrong with it); None when it can."""
        path = self.eval_path(key)
        if not path.is_file():
            return "missing"
        try:
            value = json.loads(path.read_text())
        except (ValueError, UnicodeDecodeError) as error:
            return f"{path} is not valid JSON ({error})"
        if not isinstance(value, dict):
            return f"{path} holds no evaluation object"
        numbers = [value.get("mean"), *(value.get("returns") or [None])]
        if not all(is_number(v) for v in numbers):
            return f"{path} lacks its returns or their mean"
        return None

    def read_eval(self, key: str) -> dict[str, Any] | None:
        """The stored evaluation, None when it is missing or damaged (the stage then runs again)."""
        return None if self.eval_problem(key) else json.loads(self.eval_path(key).read_text())

    # ---- status --------------------------------------------------------------------------------
    def read_status(self, key: str) -> dict[str, Any]:
        """The pipeline's record of a stage; an unreadable one counts as none (it is advisory and
        rewritten by the stage's next run)."""
        path = self.status_path(key)
        try:
            status = json.loads(path.read_text())
        except (FileNotFoundError, ValueError, UnicodeDecodeError):
            return {}
        return status if isinstance(status, dict) else {}

    def write_status(self, key: str, **values: Any) -> None:
        status = {**self.read_status(key), **values, "time": time.time()}
        atomic_write_json(self.status_path(key), status)


class LockError(RuntimeError):
    """The results folder cannot hold stage locks (its file system has no flock)."""


def _pid_alive(pid: Any) -> bool:
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except (PermissionError, TypeError, ValueError, OverflowError):
        return True  # someone else's process, or a holder record we cannot read: assume alive
    return True


class Lock:
    """An exclusive lock on a stage instance: ``flock`` on a lock file, so the kernel releases it when
    its holder dies, even by ``kill -9``; a crashed pipeline never leaves a stage locked on a local
    disk. The file names the holder (host, pid, since) for ``pipeline status``.

    On a network file system a lock can outlive its holder (an NFSv3 client that died and never came
    back). A lock held in the name of a dead process of *this* host is broken (the file is replaced);
    one held from another host cannot be checked from here, so :meth:`describe` says how to break it.
    """

    def __init__(self, path: Path):
        self.path = path
        self._fd: int | None = None

    def acquire(self) -> bool:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for attempt in range(2):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                os.close(fd)
                if attempt or not self.is_stale():
                    return False
                self.path.unlink(missing_ok=True)  # a new file: the dead holder keeps the old inode
            except OSError as error:
                os.close(fd)
                raise LockError(f"cannot lock {self.path} ({error.strerror}): the results folder's file system does "
                                "not support file locks; pass --results <folder> on a local disk or NFSv4") from None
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
        except OSError:
            return False  # no locks on this file system: acquire() says so
        finally:
            os.close(fd)
        return False

    def is_stale(self) -> bool:
        """Held in the name of a process of this host that no longer exists."""
        holder = self.holder() or {}
        return holder.get("host") == socket.gethostname() and not _pid_alive(holder.get("pid"))

    def holder(self) -> dict[str, Any] | None:
        try:
            holder = json.loads(self.path.read_text() or "null")
        except (FileNotFoundError, ValueError, UnicodeDecodeError):
            return None
        return holder if isinstance(holder, dict) else None

    def describe(self) -> str:
        """Who holds the lock, and how to break it if that host is gone."""
        holder = self.holder() or {}
        since = holder.get("since")
        when = time.strftime(" since %Y-%m-%d %H:%M", time.localtime(since)) if isinstance(since, (int, float)) \
            else ""
        return (f"by pid {holder.get('pid', '?')} on {holder.get('host', '?')}{when}; if that host is down, "
                f"delete {self.path}")

    @contextlib.contextmanager
    def held(self, what: str, poll_s: float = 0.2) -> Iterator[None]:
        """Hold the lock for the block, first waiting for whoever holds it (said once on stderr, with
        what is waited for)."""
        if not self.acquire():
            print(f"[pipeline] waiting for {what}: locked {self.describe()}", file=sys.stderr, flush=True)
            while not self.acquire():
                time.sleep(poll_s)
        try:
            yield
        finally:
            self.release()

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None
