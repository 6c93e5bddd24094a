import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
import yaml

import tia
from tests.conftest import TINY, tiny_config
from tia.config import ConfigError, load
from tia.rundir import RunDirError, read_metrics, training
from tia.train import main, train


def deterministic(lines):
    """Metric lines without the timing keys (the only ones allowed to differ between runs)."""
    return [{k: v for k, v in line.items() if not k.startswith("time/")} for line in lines]


def test_a_run_directory_holds_the_contract(tmp_path, monkeypatch):
    monkeypatch.setitem(tia.LEARNER_VERSIONS, "tia", "tia's own")  # the provenance names the run's method's version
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
                "distractor_only_loss", "actor_loss", "value_loss", "model_grad_norm", "distractor_grad_norm"):
        assert np.isfinite(losses[key]), key
    provenance = json.loads((run / "provenance.json").read_text())
    assert provenance["parameters"]["world_model"] > 0 and provenance["sessions"][-1]["finished"]
    assert provenance["learner_version"] == "tia's own"
    machine = provenance["sessions"][-1]["machine"]  # the CPU kind decides whether numbers repeat bit for bit
    assert machine["cpu"] and machine["cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    done = json.loads((run / "DONE").read_text())
    assert done["env_steps"] == 750 and done["updates"] > 0
    recon = np.load(sorted((run / "media").glob("recon_*.npz"))[-1])
    assert set(recon.files) == {"observation", "joint", "task", "distractor", "mask", "distractor_only"}
    assert recon["mask"].dtype == np.uint8 and recon["mask"].shape[-1] == 3
    assert not list(run.rglob("*.tmp"))


def test_the_device_defaults_to_auto_and_the_chosen_one_is_printed_and_recorded(tmp_path, capsys):
    assert load([]).device == "auto"
    train(tiny_config(), tmp_path / "run", progress=False)
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert f"device: {expected}" in capsys.readouterr().err
    sessions = json.loads((tmp_path / "run" / "provenance.json").read_text())["sessions"]
    assert [s["device"] for s in sessions] == [expected]


def test_logged_update_means_equal_summing_every_update_as_python_floats(tmp_path, monkeypatch):
    """The metrics stay on the device through a training phase; the numbers are those of reading
    every update's metrics as floats and summing them one by one (bitwise)."""
    from tia.agents.agent import Agent
    from tia.train import Trainer

    updates, logged = [], []
    real_update, real_log = Agent.update, Trainer.log

    def update(self, batch, env_steps, skip=frozenset()):
        metrics = real_update(self, batch, env_steps, skip)
        updates.append(metrics)
        return metrics

    def log(self):
        logged.append((dict(self.loop.update_sums), len(updates)))
        real_log(self)

    monkeypatch.setattr(Agent, "update", update)
    monkeypatch.setattr(Trainer, "log", log)
    train(tiny_config("method=tia", "budget.log_every=250"), tmp_path / "run", progress=False)
    start = 0
    assert len([1 for sums, _ in logged if sums]) >= 2
    for sums, end in logged:
        expected: dict[str, float] = {}
        for metrics in updates[start:end]:
            for key, value in metrics.items():
                expected[key] = expected.get(key, 0.0) + float(value)
        assert sums == expected
        start = end


@pytest.mark.parametrize("method, actor, value", [("dreamer", False, False), ("tia", False, False),
                                                  ("dreamer", False, True), ("dreamer", True, False)])
def test_pretraining_may_leave_the_actor_or_value_untouched(tmp_path, monkeypatch, method, actor, value):
    """agent.pretrain_actor / pretrain_value false: the pretraining updates leave that part at its
    initial weights, later ones train everything, and a logged mean divides by the updates that gave
    its metric."""
    from tia.agents.agent import Agent
    from tia.train import Trainer

    phases, updates = [], []
    real_phase, real_update = Trainer.train_phase, Agent.update

    def train_phase(self, count):
        before = {k: v.clone() for k, v in self.agent.state_dict().items()}
        real_phase(self, count)
        phases.append({k.split(".")[1] if k.startswith("behavior.") else "world_model"
                       for k, v in self.agent.state_dict().items() if not torch.equal(v, before[k])})

    def update(self, batch, env_steps, skip=frozenset()):
        metrics = real_update(self, batch, env_steps, skip)
        updates.append({k: float(v) for k, v in metrics.items()})
        return metrics

    monkeypatch.setattr(Trainer, "train_phase", train_phase)
    monkeypatch.setattr(Agent, "update", update)
    run = tmp_path / "run"
    train(tiny_config(f"method={method}", f"agent.pretrain_actor={actor}", f"agent.pretrain_value={value}",
                      "budget.pretrain=3"), run, progress=False)
    moved = {"world_model"} | {part for part, kept in (("actor", actor), ("value", value)) if kept}
    assert phases[0] == moved
    assert set.union(*phases[1:]) == {"world_model", "actor", "value"}
    for part, kept in (("actor", actor), ("value", value)):
        assert all((f"{part}_grad_norm" in m) == kept for m in updates[:3])
        assert all(f"{part}_grad_norm" in m for m in updates[3:])
    first_line = next(line for line in read_metrics(run) if "actor_grad_norm" in line)
    norms = [m["actor_grad_norm"] for m in updates[:first_line["updates"]] if "actor_grad_norm" in m]
    assert len(norms) < first_line["updates"] or actor
    assert first_line["actor_grad_norm"] == pytest.approx(sum(norms) / len(norms), rel=1e-12)


def test_finished_run_is_not_trained_again(tmp_path):
    run = tmp_path / "run"
    train(tiny_config(), run, progress=False)
    stamp = (run / "metrics.jsonl").stat().st_mtime_ns
    assert train(tiny_config(), run, progress=False)
    assert (run / "metrics.jsonl").stat().st_mtime_ns == stamp


#: Tiny runs of each method: V1 on ManyWorld, V2 on Atari Pong (100-agent-step episodes, a narrow model).
V2_TINY = ["env=atari", "env.game=pong", "env.time_limit=400", "budget.steps=1600", "budget.prefill=400",
           "budget.train_every=400", "model.width=0.125"]
LEARNERS = {"dreamer": [], "tia": ["method=tia"], "dreamerv2": ["method=dreamerv2", *V2_TINY],
            "tia_v2": ["method=tia_v2", *V2_TINY],
            # a replay of 150 agent steps: from the second episode on, draws skip the evicted ones
            "dreamerv2_evicting": ["method=dreamerv2", *V2_TINY, "method.replay_capacity=150"]}


@pytest.mark.parametrize("learner", ["dreamer", "dreamerv2"])
def test_same_seed_same_metrics(tmp_path, learner):
    train(tiny_config(*LEARNERS[learner]), tmp_path / "a", progress=False)
    train(tiny_config(*LEARNERS[learner]), tmp_path / "b", progress=False)
    assert deterministic(read_metrics(tmp_path / "a")) == deterministic(read_metrics(tmp_path / "b"))
    train(tiny_config(*LEARNERS[learner], "seed=1"), tmp_path / "c", progress=False)
    assert deterministic(read_metrics(tmp_path / "a")) != deterministic(read_metrics(tmp_path / "c"))


def stop_after(episodes):
    """A ``should_stop`` for :func:`train` that stops a session after ``episodes`` episodes."""
    calls = {"n": 0}

    def should_stop():
        calls["n"] += 1
        return calls["n"] > episodes
    return should_stop


@pytest.mark.parametrize("learner", ["tia", "dreamerv2_evicting", "tia_v2"])
def test_interrupted_and_resumed_equals_uninterrupted(tmp_path, learner):
    config = tiny_config(*LEARNERS[learner])
    train(config, tmp_path / "full", progress=False)
    assert not train(config, tmp_path / "resumed", progress=False, should_stop=stop_after(2))
    assert not (tmp_path / "resumed" / "DONE").exists()
    assert train(config, tmp_path / "resumed", progress=False)
    assert deterministic(read_metrics(tmp_path / "full")) == deterministic(read_metrics(tmp_path / "resumed"))
    sessions = json.loads((tmp_path / "resumed" / "provenance.json").read_text())["sessions"]
    assert [s["finished"] for s in sessions] == [False, True]


def test_stop_at_stops_checkpointed_there_and_the_run_without_it_resumes_as_uninterrupted(tmp_path, capsys):
    config = tiny_config()
    train(config, tmp_path / "full", progress=False)
    assert not train(tiny_config("stop_at=400"), tmp_path / "stopped", progress=False)  # the first boundary past it
    assert "stopped at a checkpoint" in capsys.readouterr().err
    state = torch.load(tmp_path / "stopped" / "checkpoints" / "latest.pt", weights_only=False)
    assert state["loop"]["env_steps"] == 500
    assert not (tmp_path / "stopped" / "DONE").exists()
    assert train(config, tmp_path / "stopped", progress=False)
    assert deterministic(read_metrics(tmp_path / "full")) == deterministic(read_metrics(tmp_path / "stopped"))


def test_a_checkpoint_without_per_metric_counts_resumes_as_before(tmp_path):
    """A checkpoint written before LoopState counted updates per metric resumes, every metric's
    mean taken over every update as then."""
    config = tiny_config("budget.log_every=1000", "budget.checkpoint_every=250")
    train(config, tmp_path / "full", progress=False)
    assert not train(config, tmp_path / "resumed", progress=False, should_stop=stop_after(2))
    path = tmp_path / "resumed" / "checkpoints" / "latest.pt"
    state = torch.load(path, weights_only=False)
    assert state["loop"]["update_sums"]  # the means still to log span the resume
    counts = state["loop"].pop("update_counts")
    state["loop"]["update_count"] = max(counts.values())  # the one count such a checkpoint kept
    torch.save(state, path)
    assert train(config, tmp_path / "resumed", progress=False)
    assert deterministic(read_metrics(tmp_path / "full")) == deterministic(read_metrics(tmp_path / "resumed"))


def tree(path):
    return {str(p.relative_to(path)): p.stat().st_mtime_ns for p in path.rglob("*") if p.is_file()}


def test_a_run_dir_holding_another_run_is_refused(tmp_path):
    train(tiny_config(), tmp_path / "run", progress=False, should_stop=lambda: True)
    with pytest.raises(ConfigError, match="holds a different run .'seed' is 0 there, 1 here"):
        train(tiny_config("seed=1"), tmp_path / "run", progress=False)
    # Execution settings are not part of a run's identity.
    assert train(tiny_config("threads=2"), tmp_path / "run", progress=False)


def test_a_finished_run_dir_refuses_another_config_and_names_the_key(tmp_path, capsys):
    run = tmp_path / "run"
    assert main([*TINY, "method=tia", f"run_dir={run}"]) == 0
    before = tree(run)
    assert main([*TINY, "method=dreamer", "seed=5", f"run_dir={run}"]) == 2
    assert "holds a different run ('method.name' is 'tia' there, 'dreamer' here)" in capsys.readouterr().err
    assert main([*TINY, "method=tia", "seed=5", f"run_dir={run}"]) == 2
    assert "('seed' is 0 there, 5 here)" in capsys.readouterr().err
    assert main([*TINY, "method=tia", f"run_dir={run}"]) == 0
    assert f"already finished: {run}" in capsys.readouterr().err
    assert tree(run) == before
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    assert main([*TINY, f"run_dir={tmp_path / 'other'}"]) == 2
    assert "is not empty and holds no config.yaml" in capsys.readouterr().err


def test_a_checkpoint_from_a_gpu_run_resumes_here_on_the_same_code_path(tmp_path):
    """What a CUDA run saves (a CUDA generator state beside the CPU one) loads onto the CPU: RNG
    states stay CPU byte tensors, Adam's step counters CPU scalars, moments on the parameters'
    device; a CPU resume ignores the CUDA generator and repeats the uninterrupted run."""
    from tia.rundir import load_checkpoint, save_checkpoint
    from tia.train import Trainer

    train(tiny_config("method=tia"), tmp_path / "full", progress=False)
    run, calls = tmp_path / "run", iter(range(100))
    train(tiny_config("method=tia"), run, progress=False, should_stop=lambda: next(calls) >= 2)
    state, _ = load_checkpoint(run, fallback=True)
    state["rng"]["cuda"] = torch.get_rng_state()  # a CUDA generator's state is a CPU byte tensor too
    save_checkpoint(run, state)
    trainer = Trainer(tiny_config("method=tia", f"run_dir={run}"), run, progress=False)
    assert torch.get_rng_state().dtype == torch.uint8
    for adam in trainer.agent.optimizers.adams.values():
        for param, moments in adam.state.items():
            assert moments["step"].device.type == "cpu" and moments["step"].dim() == 0
            assert moments["exp_avg"].device == param.device
    assert trainer.run(lambda: False)
    assert deterministic(read_metrics(tmp_path / "full")) == deterministic(read_metrics(run))


def test_a_partial_run_says_where_it_resumes(tmp_path, capsys):
    calls = iter(range(100))
    train(tiny_config(), tmp_path / "run", progress=False, should_stop=lambda: next(calls) >= 2)
    capsys.readouterr()
    train(tiny_config(), tmp_path / "run", progress=False)
    assert re.search(r"resuming from env step 500 \(checkpoint of \d{4}-\d\d-\d\d \d\d:\d\d:\d\d\)",
                     capsys.readouterr().err)


def test_a_run_being_trained_elsewhere_is_refused_and_left_as_it_was(tmp_path):
    run = tmp_path / "run"
    calls = iter(range(100))
    train(tiny_config(), run, progress=False, should_stop=lambda: next(calls) >= 2)
    before = {path: path.read_bytes() for path in run.rglob("*") if path.is_file()}
    with training(run):  # as another process resuming it would hold it
        with pytest.raises(RunDirError, match="is being trained by another process"):
            train(tiny_config(), run, progress=False)
    assert {path: path.read_bytes() for path in run.rglob("*") if path.is_file()} == before
    assert train(tiny_config(), run, progress=False)  # the lock ended with its holder: it resumes


def test_a_damaged_latest_checkpoint_resumes_from_the_previous_one(tmp_path, capsys):
    overrides = ("method=tia", "budget.checkpoint_every=250")
    train(tiny_config(*overrides), tmp_path / "full", progress=False)
    calls = iter(range(100))
    run = tmp_path / "run"
    train(tiny_config(*overrides), run, progress=False, should_stop=lambda: next(calls) >= 2)
    latest = run / "checkpoints" / "latest.pt"
    latest.write_bytes(latest.read_bytes()[:1000])  # a copy cut short
    capsys.readouterr()
    assert train(tiny_config(*overrides), run, progress=False)
    err = capsys.readouterr().err
    assert f"warning: {latest} cannot be read; resuming from {run / 'checkpoints' / 'previous.pt'}" in err
    assert "resuming from env step 500" in err  # the checkpoint the stop rotated into previous.pt
    assert deterministic(read_metrics(tmp_path / "full")) == deterministic(read_metrics(run))


def test_unreadable_checkpoints_and_config_are_named_with_what_to_do(tmp_path, capsys):
    run = tmp_path / "run"
    train(tiny_config(), run, progress=False, should_stop=lambda: True)
    (run / "checkpoints" / "latest.pt").write_bytes(b"not a checkpoint")
    assert main([*TINY, f"run_dir={run}"]) == 2
    err = capsys.readouterr().err
    assert f"{run / 'checkpoints' / 'latest.pt'} cannot be read" in err
    assert f"To recover: delete {run / 'checkpoints'} to train the run again from the start" in err
    (run / "config.yaml").write_text("method: [unclosed")
    assert main([*TINY, f"run_dir={run}"]) == 2
    assert f"{run / 'config.yaml'} is damaged (not a YAML mapping)" in capsys.readouterr().err


def test_damaged_metrics_of_a_finished_run_are_named_and_repaired(tmp_path, capsys):
    run = tmp_path / "run"
    train(tiny_config(), run, progress=False)
    good = (run / "metrics.jsonl").read_text()
    (run / "metrics.jsonl").write_text(good[:-40])  # the last line cut short
    with pytest.raises(RunDirError, match=r"metrics.jsonl line \d+ is damaged .*rerun `python -m tia.train run_dir="):
        read_metrics(run)
    assert read_metrics(run, strict=False) == [json.loads(line) for line in good.splitlines()[:-1]]
    assert train(tiny_config(), run, progress=False)
    assert f"repaired {run / 'metrics.jsonl'}" in capsys.readouterr().err
    assert (run / "metrics.jsonl").read_text() == good


def test_a_full_disk_fails_cleanly_and_the_rerun_resumes(tmp_path, monkeypatch, capsys):
    import errno

    import tia.rundir

    train(tiny_config(), tmp_path / "full", progress=False)
    run = tmp_path / "run"
    real_fsync, calls = os.fsync, iter(range(10_000))

    def fsync(fd):
        if next(calls) == 12:  # a few files into the run
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(tia.rundir.os, "fsync", fsync)
    assert main([*TINY, f"run_dir={run}"]) == 2
    err = capsys.readouterr().err
    assert "No space left on device. Nothing finished was lost" in err and "Traceback" not in err
    assert not list(run.rglob("*.tmp"))
    monkeypatch.setattr(tia.rundir.os, "fsync", real_fsync)
    assert main([*TINY, f"run_dir={run}"]) == 0
    assert deterministic(read_metrics(tmp_path / "full")) == deterministic(read_metrics(run))


def test_hydra_habits_are_supported_or_refused_with_what_to_do(tmp_path, capsys):
    assert main([*TINY, "method=tia", "--cfg", "job"]) == 0
    printed = yaml.safe_load(capsys.readouterr().out)
    assert printed["method"]["name"] == "tia" and printed["budget"]["steps"] == 750
    for args in (["-m", "method=tia"], ["--multirun"], ["method=tia,dreamer"]):
        assert main([*TINY, *args, f"run_dir={tmp_path / 'x'}"]) == 2
        assert "configs/experiment/<name>.yaml" in capsys.readouterr().err
    assert main([*TINY, "--cfg", "hydra"]) == 2
    assert "'--cfg' takes 'job' here" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_cli_reports_bad_keys_and_values_before_any_work(tmp_path, capsys):
    assert main(["method=dreamr", f"run_dir={tmp_path / 'x'}"]) == 2
    valid = "dreamer, dreamerv2, inverse, tia, tia_v2"
    assert f"unknown method preset 'dreamr'; valid choices: {valid}" in capsys.readouterr().err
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


def test_the_update_rate_counts_the_phase_in_progress():
    from tia.train import SessionClock

    clock = SessionClock(env_steps_at_start=0)
    clock.updates = 20  # the first phase, 20 updates into it after 4 s; none has ended yet
    assert clock.updates_per_s(running=4.0) == 5.0
    clock.update_seconds, clock.updates = 4.0, 30  # it ended; 10 updates into the next after 1 s
    assert clock.updates_per_s(running=1.0) == 6.0 and clock.updates_per_s() == 7.5
