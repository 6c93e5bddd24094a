import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tests.conftest import TINY, tiny_config
from tia.config import ConfigError
from tia.rundir import read_metrics
from tia.train import main, train


def deterministic(lines):
    """Metric lines without the timing keys (the only ones allowed to differ between runs)."""
    return [{k: v for k, v in line.items() if not k.startswith("time/")} for line in lines]


def test_a_run_directory_holds_the_contract(tmp_path):
    run = tmp_path / "run"
    assert train(tiny_config("method=tia", "env.distractors=1"), run, progress=False)
    for name in ("config.yaml", "provenance.json", "metrics.jsonl", "DONE", "checkpoints/latest.pt"):
        assert (run / name).is_file(), name
    assert len(list((run / "replay").glob("*.npz"))) == 3
    lines = read_metrics(run)
    assert all("env_step" in line and "updates" in line for line in lines)
    evals = [line for line in lines if "eval/return" in line]
    assert evals and evals[-1]["env_step"] == 750
    losses = [line for line in lines if "model_loss" in line][-1]
    for key in ("reward_loss", "adversary_reward_loss", "mean_predictor_loss", "image_loss",
                "disen_only_loss", "actor_loss", "value_loss", "model_grad_norm", "disen_grad_norm"):
        assert np.isfinite(losses[key]), key
    provenance = json.loads((run / "provenance.json").read_text())
    assert provenance["parameters"]["world_model"] > 0 and provenance["sessions"][-1]["finished"]
    done = json.loads((run / "DONE").read_text())
    assert done["env_steps"] == 750 and done["updates"] > 0
    recon = np.load(sorted((run / "media").glob("recon_*.npz"))[-1])
    assert set(recon.files) == {"observation", "joint", "task", "distractor", "mask", "distractor_only"}
    assert recon["mask"].dtype == np.uint8 and recon["mask"].shape[-1] == 3
    assert not list(run.rglob("*.tmp"))


def test_finished_run_is_not_trained_again(tmp_path):
    run = tmp_path / "run"
    train(tiny_config(), run, progress=False)
    stamp = (run / "metrics.jsonl").stat().st_mtime_ns
    assert train(tiny_config(), run, progress=False)
    assert (run / "metrics.jsonl").stat().st_mtime_ns == stamp


def test_same_seed_same_metrics(tmp_path):
    train(tiny_config(), tmp_path / "a", progress=False)
    train(tiny_config(), tmp_path / "b", progress=False)
    assert deterministic(read_metrics(tmp_path / "a")) == deterministic(read_metrics(tmp_path / "b"))
    train(tiny_config("seed=1"), tmp_path / "c", progress=False)
    assert deterministic(read_metrics(tmp_path / "a")) != deterministic(read_metrics(tmp_path / "c"))


def test_interrupted_and_resumed_equals_uninterrupted(tmp_path):
    train(tiny_config("method=tia"), tmp_path / "full", progress=False)
    calls = {"n": 0}

    def stop_after_two_episodes():
        calls["n"] += 1
        return calls["n"] > 2

    assert not train(tiny_config("method=tia"), tmp_path / "resumed", progress=False,
                     should_stop=stop_after_two_episodes)
    assert not (tmp_path / "resumed" / "DONE").exists()
    assert train(tiny_config("method=tia"), tmp_path / "resumed", progress=False)
    assert deterministic(read_metrics(tmp_path / "full")) == deterministic(read_metrics(tmp_path / "resumed"))
    sessions = json.loads((tmp_path / "resumed" / "provenance.json").read_text())["sessions"]
    assert [s["finished"] for s in sessions] == [False, True]


def test_a_run_dir_holding_another_run_is_refused(tmp_path):
    train(tiny_config(), tmp_path / "run", progress=False, should_stop=lambda: True)
    with pytest.raises(ConfigError, match="holds a different run .'seed' is 0 there, 1 here"):
        train(tiny_config("seed=1"), tmp_path / "run", progress=False)
    # Execution settings are not part of a run's identity.
    assert train(tiny_config("threads=2"), tmp_path / "run", progress=False)


def test_cli_reports_bad_keys_and_values_before_any_work(tmp_path, capsys):
    assert main(["method=dreamr", f"run_dir={tmp_path / 'x'}"]) == 2
    assert "unknown method preset 'dreamr'; valid choices: dreamer, inverse, tia" in capsys.readouterr().err
    assert main(["budget.stepz=3", f"run_dir={tmp_path / 'x'}"]) == 2
    assert "unknown config key 'budget.stepz'" in capsys.readouterr().err
    assert main(["budget=smoke"]) == 2
    assert "no run_dir given" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_killed_with_sigkill_and_rerun_equals_uninterrupted(tmp_path):
    overrides = [*TINY, "budget.steps=1500", "budget.checkpoint_every=250", "method=tia"]
    train(tiny_config(*overrides[len(TINY):]), tmp_path / "full", progress=False)
    run = tmp_path / "killed"
    command = [sys.executable, "-m", "tia.train", *overrides, f"run_dir={run}"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    checkpoint = run / "checkpoints" / "latest.pt"
    deadline = time.time() + 120
    while time.time() < deadline and not (checkpoint.exists() and len(read_metrics(run)) >= 3):
        time.sleep(0.05)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert not (run / "DONE").exists(), "the run finished before it could be killed"
    assert subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode == 0
    assert deterministic(read_metrics(tmp_path / "full")) == deterministic(read_metrics(run))
    assert not list(run.rglob("*.tmp"))
