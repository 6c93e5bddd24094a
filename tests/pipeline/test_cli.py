import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.cli import main
from tests.pipeline.conftest import TINY_EXPERIMENT, alive, fresh_clone, local_workers

HEAVY = ("torch", "matplotlib", "scipy", "pandas", "dm_control", "hydra")


def imported_by(*args: str, env=None) -> set[str]:
    """The heavy modules a pipeline command imports, in a fresh interpreter."""
    code = ("import sys\nfrom pipeline.cli import main\ncode = main(sys.argv[1:])\n"
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\nsys.exit(code)")
    done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr[-2000:]
    return set(eval(done.stdout.strip().splitlines()[-1]))


def test_commands_that_train_nothing_import_neither_torch_nor_the_plotting_stack(configs, store):
    import os

    configs("tiny", TINY_EXPERIMENT)
    env = {**os.environ, "TIA_CACHE_DIR": str(store.root.parent / "cache")}
    folders = ["--results", str(store.root), "--figures", str(store.figures)]
    assert imported_by("list", env=env) <= {"hydra"}  # composes every experiment once, into the cache
    for command in (["list"], ["status", "tiny", *folders], ["run", "tiny", "--dry-run", *folders]):
        assert imported_by(*command, env=env) == set(), command  # cached compositions: not even Hydra


def test_status_only_missing_shows_the_stages_the_committed_results_hold_as_held(configs, store, tmp_path, capsys):
    """On a fresh clone, status answers for --only-missing what run --only-missing would do."""
    from pipeline import experiments, runner
    from pipeline.cli import render
    from pipeline.executors import DebugExecutor

    configs("tiny", {**TINY_EXPERIMENT, "references": []})
    runner.run(experiments.load("tiny"), store, DebugExecutor())
    render(experiments.load("tiny"), store)
    clone = fresh_clone(store, tmp_path)
    stages = len(runner.plan(experiments.load("tiny"), clone))
    folders = ["--results", str(clone.root), "--figures", str(clone.figures)]
    for flags, summary in (([], f"{stages} to run"), (["--only-missing"], f"{stages} held")):
        capsys.readouterr()
        assert main(["status", "tiny", *folders, *flags]) == 0
        assert capsys.readouterr().out.splitlines()[-1].strip() == summary, flags


@pytest.mark.parametrize("flag", ["-m", "--multirun", "--cfg"])
def test_hydra_flags_are_refused_with_what_to_do(flag, capsys):
    with pytest.raises(SystemExit) as error:
        main(["run", "mini_manyworld", flag, "method=tia,dreamer"])
    assert error.value.code == 2
    assert f"'{flag}' is a Hydra flag of single runs" in capsys.readouterr().err


@pytest.mark.parametrize("flag, value, message", [
    ("--jobs", "-1", "argument --jobs: must be an integer >= 0, got '-1'"),
    ("--threads", "two", "argument --threads: must be an integer >= 0, got 'two'"),
    ("--timeout-min", "0", "argument --timeout-min: must be an integer >= 1, got '0'"),
    ("--gpus-per-node", "-2", "argument --gpus-per-node: must be an integer >= 0, got '-2'"),
])
def test_bad_counts_are_refused_with_the_valid_range(flag, value, message, capsys):
    with pytest.raises(SystemExit) as error:
        main(["run", "mini_manyworld", flag, value, "--dry-run"])
    assert error.value.code == 2
    assert message in capsys.readouterr().err


def test_a_bad_slurm_preset_is_named_before_any_work(configs, tmp_path, capsys):
    configs("tiny", TINY_EXPERIMENT)
    preset = Path(os.environ["TIA_CONFIG_DIR"]) / "slurm" / "smoke.yaml"
    preset.write_text("timeout_min: 30\ncpus_per_task: -1\n")
    results = tmp_path / "results"
    assert main(["run", "tiny", "--executor", "slurm", "--results", str(results),
                 "--figures", str(tmp_path / "figs")]) == 2
    assert f"error: {preset}: slurm key 'cpus_per_task' must be an integer >= 1, got -1" in capsys.readouterr().err
    assert not (results / "runs").exists() and not (results / "slurm").exists()


def test_a_time_limit_too_short_for_the_pre_timeout_signal_is_refused_before_any_work(configs, tmp_path, capsys,
                                                                                      monkeypatch):
    import shutil

    monkeypatch.setattr(shutil, "which", lambda name: f"/usr/bin/{name}")  # no cluster needed to refuse
    configs("tiny", TINY_EXPERIMENT)
    results = tmp_path / "results"
    assert main(["run", "tiny", "--executor", "slurm", "--timeout-min", "1", "--signal-delay-s", "30",
                 "--results", str(results), "--figures", str(tmp_path / "figs")]) == 2
    error = capsys.readouterr().err
    assert ("error: slurm timeout_min=1 with signal_delay_s=30: Slurm may send the pre-timeout signal up to 60 s "
            "before it is due, as early as 0 s after a job starts") in error
    assert error.rstrip().endswith("give timeout_min >= 2")
    assert not (results / "runs").exists() and not (results / "slurm").exists()


def test_pipelines_started_together_check_one_results_folder_without_tripping_each_other(tmp_path):
    import threading

    from pipeline.cli import check_writable

    errors = []

    def check() -> None:
        for _ in range(300):
            try:
                check_writable(tmp_path / "results", tmp_path / "figs")
            except RuntimeError as error:  # another check removed the probe this one wrote
                errors.append(error)

    threads = [threading.Thread(target=check) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == [] and not list((tmp_path / "results").iterdir())


def test_kill_stops_pipeline_run_and_its_workers_as_ctrl_c_does(configs, store):
    configs("tiny", TINY_EXPERIMENT)
    pipeline = subprocess.Popen([sys.executable, "-m", "pipeline", "run", "tiny", "--jobs", "1", "--results",
                                 str(store.root), "--figures", str(store.figures)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    while not local_workers(store.root):
        time.sleep(0.05)
    workers = local_workers(store.root)
    pipeline.send_signal(signal.SIGTERM)
    assert pipeline.wait(timeout=60) == 130
    assert not any(alive(pid) for pid in workers)  # ended before the pipeline returned, not after
    assert "interrupted: finished stages are kept" in pipeline.stderr.read()
