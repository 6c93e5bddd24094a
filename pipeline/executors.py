"""Executors run jobs (dicts, see :mod:`pipeline.worker`) and report when each one ends.

* ``debug``: in-process, one at a time (tests, debugging).
* ``local`` (default): a bounded pool of ``python -m pipeline.worker`` subprocesses, each with a set
  number of torch threads, so that jobs x threads never exceeds the cores.
* ``slurm``: submitit job arrays; on the pre-timeout signal a training job checkpoints at its next
  episode boundary and is requeued, and the requeued job resumes from that checkpoint.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pipeline.worker import execute


@dataclass
class Outcome:
    key: str
    ok: bool
    message: str = ""


class Executor:
    name = "base"
    capacity = 1

    def submit(self, jobs: list[dict[str, Any]]) -> None:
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

    def submit(self, jobs: list[dict[str, Any]]) -> None:
        for job in jobs:
            try:
                execute({**job, "threads": self.threads})
                self._done.append(Outcome(job["key"], True))
            except Exception as error:
                self._done.append(Outcome(job["key"], False, f"{type(error).__name__}: {error}"))

    def poll(self) -> list[Outcome]:
        done, self._done = self._done, []
        return done

    def active(self) -> int:
        return 0


@dataclass
class _Process:
    job: dict[str, Any]
    process: subprocess.Popen
    log: Path
    job_file: Path


class LocalExecutor(Executor):
    name = "local"

    def __init__(self, jobs: int, threads: int, log_dir: Path):
        self.capacity, self.threads = jobs, threads
        self.log_dir = log_dir
        self._running: dict[str, _Process] = {}

    def submit(self, jobs: list[dict[str, Any]]) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for job in jobs:
            job = {**job, "threads": self.threads}
            fd, name = tempfile.mkstemp(dir=self.log_dir, prefix=f"{job['key']}.", suffix=".json")
            with os.fdopen(fd, "w") as handle:
                json.dump(job, handle)
            log = self.log_dir / f"{job['key']}.log"
            env = {**os.environ, "OMP_NUM_THREADS": str(self.threads), "MKL_NUM_THREADS": str(self.threads)}
            with open(log, "ab") as out:
                process = subprocess.Popen([sys.executable, "-m", "pipeline.worker", name], stdout=out,
                                           stderr=subprocess.STDOUT, env=env, start_new_session=True)
            self._running[job["key"]] = _Process(job, process, log, Path(name))

    def poll(self) -> list[Outcome]:
        done = []
        for key, entry in list(self._running.items()):
            code = entry.process.poll()
            if code is None:
                continue
            del self._running[key]
            entry.job_file.unlink(missing_ok=True)
            tail = entry.log.read_text(errors="replace").strip().splitlines()[-1:] if code else []
            done.append(Outcome(key, code == 0, (tail[0] if tail else f"exit code {code}") if code else ""))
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


# ---- Slurm ---------------------------------------------------------------------------------------
class SlurmStage:
    """The callable a Slurm job runs. Checkpointable: on submitit's pre-timeout signal, the training
    loop (in a thread) is asked to stop at its next episode boundary, checkpoints, and the job is
    requeued; the requeued job calls this again and training resumes where it stopped."""

    def __init__(self, job: dict[str, Any]):
        self.job = job
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._result: dict[str, Any] = {}

    def __call__(self) -> bool:
        import submitit

        self._stop.clear()
        env = submitit.JobEnvironment()
        from pipeline.store import Store

        Store.at(self.job["results"], self.job["figures"]).write_status(
            self.job["key"], state="running", slurm_job=env.job_id, restarts=int(os.environ.get(
                "SLURM_RESTART_COUNT", 0)))

        def target() -> None:
            try:
                self._result["finished"] = execute(self.job, should_stop=self._stop.is_set)
            except BaseException as error:  # re-raised in the main thread
                self._result["error"] = error

        self._thread = threading.Thread(target=target, daemon=True)
        self._thread.start()
        self._thread.join()
        if "error" in self._result:
            raise self._result["error"]
        return bool(self._result.get("finished"))

    def checkpoint(self, *args: Any, **kwargs: Any):
        import submitit

        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=max(5, int(self.job.get("signal_delay_s", 60)) - 10))
        return submitit.helpers.DelayedSubmission(SlurmStage(self.job), *args, **kwargs)

    def __getstate__(self) -> dict[str, Any]:
        return {"job": self.job}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["job"])


@dataclass
class SlurmSettings:
    timeout_min: int = 60
    cpus_per_task: int = 2
    mem_gb: int = 8
    gpus_per_node: int = 0
    partition: str | None = None
    signal_delay_s: int = 60
    max_num_timeout: int = 3
    extra: dict[str, Any] = field(default_factory=dict)


def squeue_state(job_id: str) -> str | None:
    """The job's state in the queue (PENDING, RUNNING, ...), None once it has left the queue."""
    try:
        out = subprocess.run(["squeue", "-h", "-j", str(job_id), "-o", "%T"], capture_output=True, text=True,
                             timeout=30).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return out.splitlines()[0] if out else None


class SlurmExecutor(Executor):
    name = "slurm"
    capacity = 10_000  # the queue decides

    def __init__(self, settings: SlurmSettings, folder: Path):
        import shutil

        if shutil.which("sbatch") is None:
            raise RuntimeError("--executor slurm needs Slurm's sbatch on PATH")
        self.settings, self.folder = settings, folder
        self._jobs: dict[str, str] = {}  # stage key -> slurm job id
        self._store = None

    def _executor(self):
        import submitit

        s = self.settings
        executor = submitit.AutoExecutor(folder=str(self.folder / "%j"), cluster="slurm",
                                         slurm_max_num_timeout=s.max_num_timeout)
        params: dict[str, Any] = {"timeout_min": s.timeout_min, "cpus_per_task": s.cpus_per_task,
                                  "mem_gb": s.mem_gb, "slurm_signal_delay_s": s.signal_delay_s, **s.extra}
        if s.gpus_per_node:
            params["gpus_per_node"] = s.gpus_per_node
        if s.partition:
            params["slurm_partition"] = s.partition
        executor.update_parameters(**params)
        return executor

    def prepare(self, job: dict[str, Any]) -> dict[str, Any]:
        """The job as a Slurm job runs it: its CPUs as torch threads and, when it holds GPUs and the
        device was left to ``auto``, CUDA: a job that asked for a GPU must not train on its CPUs (it
        fails loudly instead where the node has no usable GPU)."""
        device = job.get("device", "auto")
        if self.settings.gpus_per_node and device == "auto":
            device = "cuda"
        return {**job, "threads": self.settings.cpus_per_task, "signal_delay_s": self.settings.signal_delay_s,
                "device": device}

    def submit(self, jobs: list[dict[str, Any]]) -> None:
        from pipeline.store import Store

        if not jobs:
            return
        executor = self._executor()
        jobs = [self.prepare(job) for job in jobs]
        with executor.batch():  # one sbatch job array
            submitted = [executor.submit(SlurmStage(job)) for job in jobs]
        for job, handle in zip(jobs, submitted):
            self._jobs[job["key"]] = str(handle.job_id)
            Store.at(job["results"], job["figures"]).write_status(
                job["key"], state="submitted", slurm_job=str(handle.job_id), slurm_folder=str(self.folder))

    def adopt(self, key: str, job_id: str) -> None:
        """Follow a job submitted by an earlier pipeline process instead of submitting it again."""
        self._jobs[key] = job_id

    def poll(self) -> list[Outcome]:

        done = []
        for key, job_id in list(self._jobs.items()):
            if squeue_state(job_id) is not None:
                continue
            del self._jobs[key]
            status = self._status(key)
            if status.get("state") == "done" or self._complete(key):
                done.append(Outcome(key, True))
            else:
                error = (status.get("error") or f"slurm job {job_id} left the queue unfinished").strip()
                done.append(Outcome(key, False, error.splitlines()[-1]))
        return done

    def _status(self, key: str) -> dict[str, Any]:
        return self._store.read_status(key) if self._store else {}

    def _complete(self, key: str) -> bool:
        return bool(self._store) and (self._store.eval_path(key).exists() or
                                      (self._store.run_dir(key) / "DONE").exists())

    def bind(self, store) -> None:
        self._store = store

    def active(self) -> int:
        return len(self._jobs)
