"""Runs one stage instance (a training run or an evaluation) and records its outcome.

The only place where the pipeline calls the learner, through its public API: ``tia.train.train``
and ``tia.evaluate.evaluate`` / ``evaluate_policy``. Executors call :func:`execute` in-process
(debug), in a subprocess (``python -m pipeline.worker <job.json> <pipeline pid>``, local) or in a Slurm
job.
"""

from __future__ import annotations

import ctypes
import dataclasses
import os
import signal
import sys
import traceback
from pathlib import Path
from typing import Callable

from tia.rundir import atomic_write_json

from pipeline.jobs import EvalPayload, Job, TrainPayload
from pipeline.store import Store


def execute(job: Job, should_stop: Callable[[], bool] | None = None) -> bool:
    """Run a job; True when its output is complete, False when it stopped early (to be resumed).
    Failures are recorded in the stage's status and re-raised."""
    store = Store.at(job.results, job.figures)
    key, payload = job.key, job.payload
    try:
        if isinstance(payload, TrainPayload):
            from tia.train import train

            config = dataclasses.replace(payload.config, threads=job.threads, device=job.device)
            store.run_dir(key).mkdir(parents=True, exist_ok=True)
            store.write_status(key, state="running", kind=job.kind)
            finished = train(config, store.run_dir(key), progress=False, should_stop=should_stop)
            store.write_status(key, state="done" if finished else "interrupted", error=None)
            return finished
        if isinstance(payload, EvalPayload):
            from tia.evaluate import evaluate

            if job.threads:
                import torch

                torch.set_num_threads(job.threads)
            result = evaluate(store.run_dir(payload.run), payload.env, payload.episodes, payload.episode_seed,
                              job.device, payload.env_seed)
        else:
            from tia.config import env_from_dict
            from tia.evaluate import evaluate_policy

            result = evaluate_policy(payload.policy, env_from_dict(payload.env), payload.episodes,
                                     payload.episode_seed, payload.env_seed)
        atomic_write_json(store.eval_path(key), {**dataclasses.asdict(payload), **result.summary(), "kind": job.kind})
        return True
    except BaseException as error:
        if not isinstance(error, KeyboardInterrupt):
            store.write_status(key, state="failed", kind=job.kind, error=traceback.format_exc())
        raise


PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


def end_with(pipeline_pid: int) -> None:
    """Have the kernel send this worker SIGTERM when the pipeline process that started it dies, even by
    SIGKILL: its flock on the stage dies with it, and an orphan still training would then share its run
    directory with the worker of the next ``pipeline run``. Linux only; elsewhere a no-op."""
    if sys.platform != "linux":
        return
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != pipeline_pid:  # it died before the request could cover it
        raise SystemExit(f"the pipeline process {pipeline_pid} that started this worker has ended")


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) > 1:
        end_with(int(args[1]))
    job = Job.from_json(Path(args[0]).read_text())
    try:
        execute(job)
    except Exception:  # recorded in the stage status; the exit code tells the executor
        traceback.print_exc()
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
