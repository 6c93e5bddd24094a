"""The Slurm executor: stages as submitit job arrays. On the pre-timeout signal a training job
checkpoints at its next episode boundary and is requeued; the requeued job resumes from that
checkpoint. A restarted pipeline follows the jobs it had submitted (their ids are in the stages'
status) instead of submitting them again.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tia.config import is_int
from tia.rundir import DONE

from pipeline.executors import Executor, Outcome
from pipeline.jobs import Job
from pipeline.store import Store
from pipeline.worker import execute


@dataclass
class SlurmSettings:
    """Resources of every job: ``configs/slurm/<budget>.yaml``, then an experiment's ``slurm:``
    block, then the command line's flags (the fields marked ``flag``)."""

    # "minimum": the least value the flag takes (a job cannot run without time, a CPU or memory).
    timeout_min: int = field(default=60, metadata={"flag": True, "minimum": 1})  # wall-clock limit of one attempt
    cpus_per_task: int = field(default=2, metadata={"flag": True, "minimum": 1})  # also the job's torch threads
    mem_gb: int = field(default=8, metadata={"flag": True, "minimum": 1})
    gpus_per_node: int = field(default=0, metadata={"flag": True})  # > 0: the job trains on CUDA
    partition: str | None = field(default=None, metadata={"flag": True})
    signal_delay_s: int = field(default=60, metadata={"flag": True})  # pre-timeout signal this early
    max_num_timeout: int = 3  # requeues at the time limit before a job counts as failed
    extra: dict[str, Any] = field(default_factory=dict)  # further submitit parameters, as they are


#: The keys an experiment's ``slurm:`` block may set.
SLURM_KEYS = tuple(f.name for f in dataclasses.fields(SlurmSettings) if f.name != "extra")
#: The keys the command line sets, as ``--timeout-min`` and so on.
SLURM_FLAGS = tuple(f for f in dataclasses.fields(SlurmSettings) if f.metadata.get("flag"))


def minimum_of(setting: dataclasses.Field) -> int | None:
    """The least integer a setting takes (its field's "minimum", else 0); None for a text setting."""
    return None if "str" in str(setting.type) else setting.metadata.get("minimum", 0)


def settings_error(values: dict[str, Any]) -> str | None:
    """What is wrong with Slurm settings read from a file (an experiment's ``slurm:`` block or a
    ``configs/slurm`` preset): an unknown key, or a value of the wrong type or below its field's
    minimum. None when nothing is; submitit would otherwise take them and Slurm refuse the job."""
    fields = {f.name: f for f in dataclasses.fields(SlurmSettings)}
    for key, value in values.items():
        if key not in SLURM_KEYS:
            return f"unknown slurm key '{key}'; valid keys: {', '.join(SLURM_KEYS)}"
        minimum = minimum_of(fields[key])
        if minimum is None:
            if value is not None and not isinstance(value, str):
                return f"slurm key '{key}' must be a string, got {value!r}"
        elif not is_int(value) or value < minimum:
            return f"slurm key '{key}' must be an integer >= {minimum}, got {value!r}"
    return None


#: How much earlier than asked Slurm may send the pre-timeout signal ("due to the resolution of event
#: handling", sbatch(1) on --signal).
SIGNAL_EARLY_S = 60
#: Time a job needs from its start until submitit catches that signal (Python, then the unpickling
#: of the stage): a signal before then kills the job instead of requeueing it. Its imports took about
#: 1 s here; the rest is room for a loaded node or a slow shared file system.
STARTUP_S = 20


def signal_timing_error(settings: SlurmSettings) -> str | None:
    """Why a job with these settings could be signalled before it can catch the signal, or None."""
    limit_s = 60 * settings.timeout_min
    earliest = limit_s - settings.signal_delay_s - SIGNAL_EARLY_S
    if earliest >= STARTUP_S:
        return None
    needed = -(-(settings.signal_delay_s + SIGNAL_EARLY_S + STARTUP_S) // 60)
    largest_delay = limit_s - SIGNAL_EARLY_S - STARTUP_S
    return (f"slurm timeout_min={settings.timeout_min} with signal_delay_s={settings.signal_delay_s}: Slurm may "
            f"send the pre-timeout signal up to {SIGNAL_EARLY_S} s before it is due, as early as {max(earliest, 0)} s "
            f"after a job starts, before the job can catch it (about {STARTUP_S} s), and the job would die instead "
            f"of being requeued; give timeout_min >= {needed}"
            + (f" or signal_delay_s <= {largest_delay}" if largest_delay >= 0 else ""))


class SlurmStage:
    """The callable a Slurm job runs. Checkpointable: on submitit's pre-timeout signal, the training
    loop (in a thread) is asked to stop at its next episode boundary, checkpoints, and the job is
    requeued; the requeued job calls this again and training resumes where it stopped."""

    def __init__(self, job: Job):
        self.job = job
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._result: dict[str, Any] = {}

    def __call__(self) -> bool:
        import submitit

        self._stop.clear()
        env = submitit.JobEnvironment()
        Store.at(self.job.results, self.job.figures).write_status(
            self.job.key, state="running", slurm_job=env.job_id, restarts=int(os.environ.get(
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
            self._thread.join(timeout=max(5, self.job.signal_delay_s - 10))
        return submitit.helpers.DelayedSubmission(SlurmStage(self.job), *args, **kwargs)

    def __getstate__(self) -> dict[str, Any]:
        return {"job": self.job.to_json()}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(Job.from_json(state["job"]))


class QueueUnreadable(RuntimeError):
    """squeue gave no answer (a busy or restarting controller): nothing is known about the jobs."""


def queue_states(job_ids: list[str]) -> dict[str, str]:
    """The state (PENDING, RUNNING, COMPLETING, ...) of each of these jobs that is still in Slurm's
    queue, from one squeue call however many jobs are followed; a job absent from the answer has
    left the queue. Array tasks are named as submitit names them (``<array id>_<index>``)."""
    if not job_ids:
        return {}
    try:
        answer = subprocess.run(["squeue", "-h", "--array", "-j", ",".join(sorted(set(job_ids))), "-o", "%i %T"],
                                capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError) as error:
        raise QueueUnreadable(str(error)) from error
    if answer.returncode != 0:
        if "Invalid job id" in answer.stderr:  # squeue's answer for a single job that has left the queue
            return {}
        raise QueueUnreadable(answer.stderr.strip() or f"squeue exited with status {answer.returncode}")
    return dict(line.split(maxsplit=1) for line in answer.stdout.splitlines() if " " in line)


def job_summary(job_id: str) -> str:
    """Slurm's account of how a job ended (state, reason, exit code) while the controller still holds
    it (MinJobAge, 300 s by default); empty when it no longer does."""
    try:
        answer = subprocess.run(["scontrol", "show", "job", "-o", job_id], capture_output=True, text=True,
                                timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return ""
    fields = dict(item.split("=", 1) for item in answer.split() if "=" in item)
    return " ".join(f"{key}={fields[key]}" for key in ("JobState", "Reason", "ExitCode") if key in fields)


class SlurmExecutor(Executor):
    name = "slurm"
    capacity = 10_000  # the queue decides

    def __init__(self, settings: SlurmSettings, folder: Path):
        if shutil.which("sbatch") is None:
            raise RuntimeError("--executor slurm needs Slurm's sbatch on PATH")
        problem = signal_timing_error(settings)
        if problem:
            raise RuntimeError(problem)
        self.settings, self.folder = settings, folder
        self._jobs: dict[str, str] = {}  # stage key -> slurm job id
        self._store: Store | None = None
        self._warned_at = -float("inf")  # when squeue's silence was last reported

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

    def prepare(self, job: Job) -> Job:
        """The job as a Slurm job runs it: its CPUs as torch threads and, when it holds GPUs and the
        device was left to ``auto``, CUDA: a job that asked for a GPU must not train on its CPUs (it
        fails loudly instead where the node has no usable GPU)."""
        device = "cuda" if self.settings.gpus_per_node and job.device == "auto" else job.device
        return dataclasses.replace(job, threads=self.settings.cpus_per_task,
                                   signal_delay_s=self.settings.signal_delay_s, device=device)

    def submit(self, jobs: list[Job]) -> None:
        if not jobs:
            return
        executor = self._executor()
        jobs = [self.prepare(job) for job in jobs]
        with executor.batch():  # one sbatch job array
            submitted = [executor.submit(SlurmStage(job)) for job in jobs]
        for job, handle in zip(jobs, submitted):
            self._jobs[job.key] = str(handle.job_id)
            Store.at(job.results, job.figures).write_status(
                job.key, state="submitted", slurm_job=str(handle.job_id), slurm_folder=str(self.folder))

    def bind(self, store: Store) -> None:
        self._store = store

    def follow(self, key: str, status: dict[str, Any]) -> bool:
        """Follow a job submitted by an earlier pipeline process instead of submitting it again."""
        if not status.get("slurm_job"):
            return False
        self._jobs[key] = status["slurm_job"]
        return True

    def poll(self) -> list[Outcome]:
        try:
            queued = queue_states(list(self._jobs.values()))
        except QueueUnreadable as error:  # the jobs are as they were: ask again at the next poll
            if time.monotonic() - self._warned_at > 60:
                self._warned_at = time.monotonic()
                print(f"warning: squeue did not answer ({error}); still following {len(self._jobs)} slurm jobs",
                      file=sys.stderr, flush=True)
            return []
        done = []
        for key, job_id in list(self._jobs.items()):
            if job_id in queued:
                continue
            del self._jobs[key]
            status = self._store.read_status(key) if self._store else {}
            if status.get("state") == "done" or self._complete(key):
                done.append(Outcome(key, True))
            elif status.get("error"):
                done.append(Outcome(key, False, status["error"].strip().splitlines()[-1]))
            else:  # it ended before our code could record why: Slurm's reason and the job's logs
                summary = job_summary(job_id)
                done.append(Outcome(key, False, f"slurm job {job_id} left the queue unfinished"
                                    f"{f' ({summary})' if summary else ''}; its logs: {self.folder / job_id}"))
        return done

    def _complete(self, key: str) -> bool:
        return bool(self._store) and (self._store.eval_path(key).exists() or
                                      (self._store.run_dir(key) / DONE).exists())

    def active(self) -> int:
        return len(self._jobs)
