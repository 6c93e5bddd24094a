"""The Slurm executor against a real single-node cluster (.ci/slurm.sh up starts one)."""

import json
import os
import shutil
import subprocess
import sys
import time

import pytest

from pipeline import experiments, runner
from pipeline.executors import DebugExecutor
from pipeline.slurm import SlurmExecutor, SlurmSettings
from tests.pipeline.conftest import TINY_BUDGET, TINY_EXPERIMENT
from tia.rundir import is_done, read_metrics


def slurm_available() -> bool:
    if shutil.which("sbatch") is None:
        return False
    try:
        return "idle" in subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True,
                                        timeout=10).stdout or "mix" in subprocess.run(
            ["sinfo", "-h", "-o", "%T"], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return False


pytestmark = [pytest.mark.slow, pytest.mark.slurm,
              pytest.mark.skipif(not slurm_available(), reason="no Slurm cluster (start one: .ci/slurm.sh up)")]


@pytest.fixture
def prompt_requeue():
    """Slurm holds a requeued job for about 2 minutes (reason BeginTime); release it soon instead so
    that the requeue test costs seconds, not minutes. The requeue itself is Slurm's and submitit's.
    Not at once: slurmd refuses a relaunch in the same second as the kill of the attempt before
    ("Job credential revoked", and the job fails), so a job is released at the poll after the one
    that first saw it held."""
    import threading

    stop = threading.Event()

    def release() -> None:
        seen_held: set[str] = set()
        while not stop.wait(2.0):
            out = subprocess.run(["squeue", "-h", "-o", "%i %r"], capture_output=True, text=True).stdout
            held = {job for job, reason in (line.split(maxsplit=1) for line in out.splitlines() if " " in line)
                    if reason.strip() == "BeginTime"}
            for job in held & seen_held:
                subprocess.run(["scontrol", "update", f"JobId={job}", "StartTime=now"], capture_output=True)
            seen_held = held

    thread = threading.Thread(target=release, daemon=True)
    thread.start()
    yield
    stop.set()
    thread.join()


def deterministic(lines):
    return [{k: v for k, v in line.items() if not k.startswith("time/")} for line in lines]


def test_an_experiment_runs_through_slurm_job_arrays(configs, store):
    configs("tiny", TINY_EXPERIMENT)
    experiment = experiments.load("tiny")
    executor = SlurmExecutor(SlurmSettings(timeout_min=10, cpus_per_task=1, mem_gb=2), store.root / "slurm")
    result = runner.run(experiment, store, executor)
    assert result["failed"] == {} and result["done"] == result["total"]
    assert all(is_done(store.run_dir(run.key)) for run in experiment.runs)
    jobs = {store.read_status(run.key)["slurm_job"] for run in experiment.runs}
    assert all("_" in job for job in jobs), jobs  # array tasks: <array id>_<index>


def test_time_limit_forces_checkpoint_requeue_and_resume_with_the_same_result(configs, store, tmp_path,
                                                                               prompt_requeue):
    from pipeline.store import Store

    long_run = {**TINY_EXPERIMENT, "cells": TINY_EXPERIMENT["cells"][:1], "evaluations": [], "references": [],
                # About 3 minutes of work on this 2-core Intel Xeon (10 in CI on a slow day): a 2-minute job
                # whose signal is due 40 s before its end gets it 20 to 80 s after it starts (Slurm may
                # send it up to 60 s early), so the first attempt cannot finish.
                "budgets": {"smoke": {"overrides": [*TINY_BUDGET, "budget.steps=12000", "budget.train_steps=60",
                                                    "budget.batch_size=8", "budget.eval_every=4000",
                                                    "budget.log_every=1000", "budget.checkpoint_every=1000"]}}}
    configs("long", long_run)
    experiment = experiments.load("long")
    clean = Store.at(tmp_path / "clean", tmp_path / "clean_figs")
    runner.run(experiment, clean, DebugExecutor(threads=1))  # the thread count of the Slurm jobs: same numbers
    # Every attempt checkpoints and makes progress; the requeue cap only has to outlast a machine
    # several times slower than the one the work was sized on (at a third of its speed, with the
    # learning test beside it: 10 attempts of 41 to 87 s).
    executor = SlurmExecutor(SlurmSettings(timeout_min=2, cpus_per_task=1, mem_gb=2, signal_delay_s=40,
                                           max_num_timeout=40), store.root / "slurm")
    result = runner.run(experiment, store, executor)
    assert result["failed"] == {}
    key = experiment.runs[0].key
    sessions = json.loads((store.run_dir(key) / "provenance.json").read_text())["sessions"]
    assert len(sessions) >= 2 and not sessions[0]["finished"] and sessions[-1]["finished"]
    assert store.read_status(key).get("restarts", 0) >= 1
    assert deterministic(read_metrics(store.run_dir(key))) == deterministic(read_metrics(clean.run_dir(key)))


def test_a_restarted_pipeline_follows_its_queued_jobs_instead_of_submitting_again(configs, store):
    configs("tiny", TINY_EXPERIMENT)
    experiment = experiments.load("tiny")
    command = [sys.executable, "-m", "pipeline", "run", "tiny", "--executor", "slurm", "--timeout-min", "10",
               "--cpus-per-task", "1", "--mem-gb", "2", "--results", str(store.root), "--figures", str(store.figures)]
    first = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=os.environ.copy())
    deadline = time.time() + 120
    while time.time() < deadline and not all(store.read_status(r.key).get("slurm_job") for r in experiment.runs):
        time.sleep(0.5)
    first.kill()
    first.wait()
    submitted = {r.key: store.read_status(r.key)["slurm_job"] for r in experiment.runs}
    assert subprocess.run(command, stdout=subprocess.DEVNULL, env=os.environ.copy()).returncode == 0
    assert {r.key: store.read_status(r.key)["slurm_job"] for r in experiment.runs} == submitted
    assert all(is_done(store.run_dir(r.key)) for r in experiment.runs)
    assert all(len(json.loads((store.run_dir(r.key) / "provenance.json").read_text())["sessions"]) == 1
               for r in experiment.runs)
