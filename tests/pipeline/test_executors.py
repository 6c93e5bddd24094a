import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from pipeline import experiments
from pipeline.cli import make_executor, parse
from pipeline.executors import failure
from pipeline.jobs import Job, ReferencePayload
from tests.pipeline.conftest import TINY_EXPERIMENT, alive, local_workers


def job_on(device: str) -> Job:
    return Job("k", ReferencePayload("random", "in_domain", {}, 1, 0, 0), "results", "figures", device)


def slurm_executor(configs, store, monkeypatch, *flags):
    monkeypatch.setattr(shutil, "which", lambda name: f"/usr/bin/{name}")  # no cluster needed to build jobs
    configs("tiny", TINY_EXPERIMENT)
    args = parse(["run", "tiny", "--executor", "slurm", "--results", str(store.root), *flags])
    return args, make_executor(args, experiments.load("tiny"), store)


def test_a_slurm_job_that_holds_a_gpu_trains_on_cuda(configs, store, monkeypatch):
    args, executor = slurm_executor(configs, store, monkeypatch, "--gpus-per-node", "1", "--cpus-per-task", "8")
    assert args.device == "auto"  # the default everywhere
    job = executor.prepare(job_on(args.device))
    assert job.device == "cuda" and job.threads == 8
    assert executor.prepare(job_on("cpu")).device == "cpu"  # an explicit choice stays


def test_a_slurm_job_without_gpus_keeps_the_device_it_was_given(configs, store, monkeypatch):
    args, executor = slurm_executor(configs, store, monkeypatch)
    assert executor.prepare(job_on(args.device)).device == "auto"


class FakeSlurm:
    """squeue and scontrol as subprocess.run sees them: squeue answers with ``queue`` (or fails with
    ``error``), scontrol with ``ended``; every squeue call is recorded."""

    def __init__(self, queue: str = "", error: str = "", ended: str = ""):
        self.queue, self.error, self.ended, self.squeue_calls = queue, error, ended, []

    def __call__(self, command, **kwargs):
        if command[0] == "squeue":
            self.squeue_calls.append(command)
            return subprocess.CompletedProcess(command, 1 if self.error else 0, self.queue, self.error)
        return subprocess.CompletedProcess(command, 0, self.ended, "")


def following(configs, store, monkeypatch, slurm: FakeSlurm, jobs: dict[str, str]):
    _, executor = slurm_executor(configs, store, monkeypatch)
    monkeypatch.setattr(subprocess, "run", slurm)
    executor.bind(store)
    for key, job_id in jobs.items():
        assert executor.follow(key, {"slurm_job": job_id})
    return executor


def test_slurm_jobs_are_read_from_the_queue_in_one_squeue_call(configs, store, monkeypatch):
    slurm = FakeSlurm(queue="8_1 RUNNING\n9 PENDING\n",
                      ended="JobId=7 JobName=x JobState=FAILED Reason=NonZeroExitCode Dependency=(null) ExitCode=1:0")
    executor = following(configs, store, monkeypatch, slurm, {"a": "7", "b": "8_1", "c": "9"})
    [outcome] = executor.poll()
    assert len(slurm.squeue_calls) == 1 and "7,8_1,9" in slurm.squeue_calls[0]
    assert outcome.key == "a" and not outcome.ok
    assert outcome.message == ("slurm job 7 left the queue unfinished (JobState=FAILED Reason=NonZeroExitCode "
                             f"ExitCode=1:0); its logs: {store.root / 'slurm' / '7'}")
    assert executor.active() == 2


def test_a_slurm_job_squeue_no_longer_knows_has_left_the_queue(configs, store, monkeypatch):
    slurm = FakeSlurm(error="slurm_load_jobs error: Invalid job id specified\n")
    executor = following(configs, store, monkeypatch, slurm, {"a": "7"})
    [outcome] = executor.poll()
    assert outcome.key == "a" and not outcome.ok
    assert outcome.message.startswith("slurm job 7 left the queue unfinished; its logs: ")


def test_a_controller_that_does_not_answer_fails_no_job(configs, store, monkeypatch, capsys):
    slurm = FakeSlurm(error="slurm_load_jobs error: Socket timed out on send/recv operation\n")
    executor = following(configs, store, monkeypatch, slurm, {"a": "7", "b": "8_1"})
    assert executor.poll() == [] and executor.poll() == []
    assert executor.active() == 2
    warnings = capsys.readouterr().err.splitlines()
    assert warnings == ["warning: squeue did not answer (slurm_load_jobs error: Socket timed out on send/recv "
                        "operation); still following 2 slurm jobs"]  # once a minute, not once a poll
    slurm.error, slurm.queue = "", "8_1 RUNNING\n"
    assert [outcome.key for outcome in executor.poll()] == ["a"]


def test_a_local_worker_names_its_error_or_the_signal_that_ended_it(tmp_path):
    log = tmp_path / "k.log"
    log.write_text("step 12000 ...\nTraceback (most recent call last):\nFloatingPointError: non-finite loss\n")
    assert failure(1, log) == "FloatingPointError: non-finite loss"
    # A killed worker's last line is whatever it printed last, not why it ended.
    assert failure(-9, log) == f"worker killed by SIGKILL (the kernel's out-of-memory killer sends it); its log: {log}"
    assert failure(-15, log) == f"worker killed by SIGTERM; its log: {log}"
    log.write_text("")
    assert failure(2, log) == f"exit code 2; its log: {log}"


# A pipeline process that starts one long local job (a random policy playing for hours) and waits to
# be killed.
PIPELINE = """
import sys, time
from pathlib import Path
from pipeline.executors import LocalExecutor
from pipeline.jobs import Job, ReferencePayload
from tia.config import env_preset

executor = LocalExecutor(1, 1, Path(sys.argv[1]) / "logs")
executor.submit([Job("k", ReferencePayload("random", "in_domain", env_preset("manyworld"), 10**6, 0, 0),
                     sys.argv[1], sys.argv[1], "cpu")])
time.sleep(600)
"""


@pytest.mark.skipif(sys.platform != "linux", reason="the kernel's parent-death signal is Linux's")
@pytest.mark.parametrize("after_s", [0.0, 5.0])  # before the worker has asked for the signal, and after
def test_a_local_worker_ends_when_its_pipeline_is_killed(tmp_path, after_s):
    pipeline = subprocess.Popen([sys.executable, "-c", PIPELINE, str(tmp_path)])
    while not local_workers(tmp_path):
        time.sleep(0.05)
    [worker] = local_workers(tmp_path)
    time.sleep(after_s)
    assert alive(worker)
    os.kill(pipeline.pid, signal.SIGKILL)  # no handler runs: only the kernel can end the worker
    pipeline.wait()
    deadline = time.time() + 30
    while alive(worker) and time.time() < deadline:
        time.sleep(0.1)
    assert not alive(worker), (tmp_path / "logs" / "k.log").read_text()
