"""Executors run jobs (:class:`pipeline.jobs.Job`) and report when each one ends.

* ``debug``: in-process, one at a time (tests, debugging).
* ``local`` (default): a bounded pool of ``python -m pipeline.worker`` subprocesses, each with a set
  number of torch threads, so that jobs x threads never exceeds the cores.
* ``slurm`` (:mod:`pipeline.slurm`): submitit job arrays, requeued at their time limit.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pipeline.jobs import Job
from pipeline.worker import execute

if TYPE_CHECKING:
    from pipeline.store import Store


@dataclass
class Outcome:
    key: str
    ok: bool
    message: str = ""


class Executor:
    """What the runner needs of an executor: capacity, submit, poll, and the hooks below."""

    name = "base"
    capacity = 1

    def bind(self, store: Store) -> None:
        """Called once before anything is submitted, with the results folder of the run."""

    def follow(self, key: str, status: dict[str, Any]) -> bool:
        """Whether this executor follows a stage that an earlier pipeline process submitted (its
        recorded ``status`` says how), instead of running it again; it then reports its outcome."""
        return False

    def submit(self, jobs: list[Job]) -> None:
        raise NotImplementedError

    def poll(self) -> list[Outcome]:
        raise NotImplementedError

    def active(self) -> int:
        raise NotImplementedError

    def shutdown(self) -> None:
        pass


class DebugExecutor(Executor):
    name = "debug"

    def __init__(self, threads: int = 0) -> None:
        self.threads = threads  # torch threads of this process while a job runs (0: leave as is)
        self._done: list[Outcome] = []

    def submit(self, jobs: list[Job]) -> None:
        for job in jobs:
            try:
                execute(dataclasses.replace(job, threads=self.threads))
                self._done.append(Outcome(job.key, True))
            except Exception as error:
                self._done.append(Outcome(job.key, False, f"{type(error).__name__}: {error}"))

    def poll(self) -> list[Outcome]:
        done, self._done = self._done, []
        return done

    def active(self) -> int:
        return 0


@dataclass
class _Process:
    job: Job
    process: subprocess.Popen
    log: Path
    job_file: Path


def failure(code: int, log: Path) -> str:
    """Why a worker process that exited with ``code`` failed: the last line of its log (the error,
    for an exception the worker caught) or, where a signal ended it before it could say, the signal."""
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:  # a real-time signal has no name
            name = f"signal {-code}"
        hint = " (the kernel's out-of-memory killer sends it)" if -code == signal.SIGKILL else ""
        return f"worker killed by {name}{hint}; its log: {log}"
    tail = log.read_text(errors="replace").strip().splitlines()[-1:]
    return tail[0] if tail else f"exit code {code}; its log: {log}"


class LocalExecutor(Executor):
    name = "local"

    def __init__(self, jobs: int, threads: int, log_dir: Path):
        self.capacity, self.threads = jobs, threads
        self.log_dir = log_dir
        self._running: dict[str, _Process] = {}

    def submit(self, jobs: list[Job]) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for job in jobs:
            job = dataclasses.replace(job, threads=self.threads)
            fd, name = tempfile.mkstemp(dir=self.log_dir, prefix=f"{job.key}.", suffix=".json")
            with os.fdopen(fd, "w") as handle:
                handle.write(job.to_json())
            log = self.log_dir / f"{job.key}.log"
            env = {**os.environ, "OMP_NUM_THREADS": str(self.threads), "MKL_NUM_THREADS": str(self.threads)}
            with open(log, "ab") as out:
                process = subprocess.Popen([sys.executable, "-m", "pipeline.worker", name, str(os.getpid())],
                                           stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True)
            self._running[job.key] = _Process(job, process, log, Path(name))

    def poll(self) -> list[Outcome]:
        done = []
        for key, entry in list(self._running.items()):
            code = entry.process.poll()
            if code is None:
                continue
            del self._running[key]
            entry.job_file.unlink(missing_ok=True)
            done.append(Outcome(key, code == 0, failure(code, entry.log) if code else ""))
        return done

    def active(self) -> int:
        return len(self._running)

    def shutdown(self) -> None:
        for entry in self._running.values():
            entry.process.terminate()
        for entry in self._running.values():
            try:
                entry.process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                entry.process.kill()
