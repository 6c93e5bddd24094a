import shutil

from pipeline import experiments
from pipeline.cli import make_executor, parse
from pipeline.jobs import Job, ReferencePayload
from tests.pipeline.conftest import TINY_EXPERIMENT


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
