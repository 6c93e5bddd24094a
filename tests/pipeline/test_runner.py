import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from pipeline import experiments, runner
from pipeline.cli import main
from pipeline.executors import DebugExecutor
from tests.pipeline.conftest import TINY_EXPERIMENT
from tia.rundir import is_done


def tree(path: Path) -> dict[str, int]:
    return {str(p.relative_to(path)): p.stat().st_mtime_ns for p in path.rglob("*") if p.is_file()} \
        if path.exists() else {}


def sessions(store, key) -> int:
    return len(json.loads((store.run_dir(key) / "provenance.json").read_text())["sessions"])


def test_dry_run_prints_the_dag_and_touches_nothing(configs, store, tmp_path, capsys):
    configs("tiny", TINY_EXPERIMENT)
    before = tree(tmp_path)
    assert main(["run", "tiny", "--dry-run", "--results", str(store.root), "--figures", str(store.figures)]) == 0
    out = capsys.readouterr().out
    assert "[ to run] train     train env.distractors=0,method=dreamer seed=0  <- missing" in out
    assert "reference servo policy on transfer (manyworld, 3 distractors)" in out
    assert tree(tmp_path) == before


@pytest.mark.parametrize("name", experiments.available())
def test_every_configured_experiment_dry_runs_on_a_fresh_machine(name, store, tmp_path, capsys):
    before = tree(tmp_path)
    assert main(["run", name, "--dry-run", "--results", str(store.root), "--figures", str(store.figures)]) == 0
    out = capsys.readouterr().out
    runs = len(experiments.load(name).runs)
    assert out.count("[ to run] train ") == runs > 0
    assert tree(tmp_path) == before


def test_progress_counts_training_and_evaluation_steps_and_gives_an_eta(store):
    import io

    from pipeline.dag import EVAL, TRAIN, Node
    from tia.rundir import write_metrics

    train = Node("t", TRAIN, "train", [], {"config": {"budget": {"steps": 1000}}}, "train|a")
    evaluation = Node("e", EVAL, "evaluate", ["t"], {"episodes": 4, "env": {"time_limit": 250}}, "eval|a")
    stream = io.StringIO()
    progress = runner.Progress({"t": train, "e": evaluation}, stream, start=time.time() - 60)
    progress.show(set(), [train], store, force=True)
    assert "0/2 stages done | running 1 (env steps 0/1000) | 1.0 min" in stream.getvalue()
    assert "ETA" not in stream.getvalue()  # no rate yet
    store.run_dir("t").mkdir(parents=True)
    write_metrics(store.run_dir("t"), [{"env_step": 500}])
    progress.show(set(), [train], store, force=True)
    # 500 of 2,000 env steps (1,000 training, 4 x 250 evaluation) in a minute: 3 minutes to go.
    assert "(env steps 500/1000) | 1.0 min, ETA 3.0 min" in stream.getvalue().splitlines()[-1]


def test_overrides_and_flags_mix_in_any_order(configs, store, capsys):
    configs("tiny", TINY_EXPERIMENT)
    folders = ["--results", str(store.root), "--figures", str(store.figures)]
    assert main(["run", "tiny", "--dry-run", "seeds=[5]", *folders]) == 0
    assert "train env.distractors=0,method=dreamer seed=5" in capsys.readouterr().out
    with pytest.raises(SystemExit) as error:
        main(["run", "tiny", "--dry-run", "--dryrun", *folders])
    assert error.value.code == 2 and "unrecognized arguments: --dryrun" in capsys.readouterr().err


def test_run_then_rerun_does_nothing_twice_and_explains_changes(configs, store, capsys):
    configs("tiny", TINY_EXPERIMENT)
    experiment = experiments.load("tiny")
    result = runner.run(experiment, store, DebugExecutor())
    assert result["failed"] == {} and result["done"] == result["total"] == 12
    assert all(is_done(store.run_dir(run.key)) for run in experiment.runs)
    stamps = {run.key: (store.run_dir(run.key) / "DONE").stat().st_mtime_ns for run in experiment.runs}
    assert all(state == "done" for _, state, _ in runner.plan(experiment, store))
    assert runner.run(experiment, store, DebugExecutor())["done"] == 12
    assert stamps == {run.key: (store.run_dir(run.key) / "DONE").stat().st_mtime_ns for run in experiment.runs}
    assert all(sessions(store, run.key) == 1 for run in experiment.runs)

    # Change one cell: only it and its evaluations would run, and the dry run says why.
    configs("tiny", {**TINY_EXPERIMENT, "cells": [TINY_EXPERIMENT["cells"][0],
                                                 {"method": "tia", "env.distractors": 1,
                                                  "method.lambda_os": 3.0}]})
    rows = {node.slot: (state, reason) for node, state, reason in runner.plan(experiments.load("tiny"), store)}
    assert rows["train|env.distractors=0,method=dreamer|seed=0"] == ("done", "")
    changed = [(state, reason) for slot, (state, reason) in rows.items() if slot.startswith("train|") and
               "lambda_os" in slot]
    assert changed == [("to run", "missing")]  # a new slot: the cell id names its values
    configs("tiny", {**TINY_EXPERIMENT, "overrides": [*TINY_EXPERIMENT["overrides"], "agent.horizon=10"]})
    rows = {node.slot: (state, reason) for node, state, reason in runner.plan(experiments.load("tiny"), store)}
    assert rows["train|env.distractors=0,method=dreamer|seed=0"] == ("to run",
                                                                     "config changed (agent.horizon: 15 -> 10)")


def test_learner_change_is_named(configs, store, monkeypatch):
    configs("tiny", {**TINY_EXPERIMENT, "cells": TINY_EXPERIMENT["cells"][:1], "references": []})
    runner.run(experiments.load("tiny"), store, DebugExecutor())
    import pipeline.dag
    import pipeline.experiments

    monkeypatch.setattr(pipeline.experiments, "LEARNER_VERSION", "next")
    monkeypatch.setattr(pipeline.dag, "LEARNER_VERSION", "next")
    rows = runner.plan(experiments.load("tiny"), store)
    assert {(state, reason) for node, state, reason in rows if node.kind == "train"} == {
        ("to run", "learner changed (1 -> next)")}


def test_a_failed_run_is_isolated_recorded_and_shown_as_missing_seeds(configs, store, capsys):
    bad = {"method": "dreamer", "env.distractors": 1, "agent.grad_clip": "nan"}
    configs("tiny", {**TINY_EXPERIMENT, "cells": [*TINY_EXPERIMENT["cells"], bad]})
    experiment = experiments.load("tiny")
    result = runner.run(experiment, store, DebugExecutor(), keep_going=True)
    failed_run = next(r for r in experiment.runs if r.cell.startswith("agent.grad_clip=nan"))
    assert failed_run.key in result["failed"] and "non-finite" in result["failed"][failed_run.key]
    assert len(result["failed"]) == 3  # the run and its two evaluations, skipped
    assert all(is_done(store.run_dir(r.key)) for r in experiment.runs if r is not failed_run)
    assert store.read_status(failed_run.key)["state"] == "failed"
    rows = {node.key: (state, reason) for node, state, reason in runner.plan(experiment, store)}
    assert rows[failed_run.key][0] == "failed" and "non-finite" in rows[failed_run.key][1]
    from pipeline.cli import render

    render(experiment, store)
    table = json.loads((store.figure_dir("tiny") / "table4.json").read_text())
    assert any("missing (0/1 seeds)" in cell for row in table["rows"] for cell in row)
    assert main(["status", "tiny", "--results", str(store.root), "--figures", str(store.figures)]) == 0
    assert "error: FloatingPointError: non-finite" in capsys.readouterr().out


def test_aggregates_outlive_the_raw_runs_while_their_stages_are_current(configs, store, tmp_path):
    """A fresh clone has the committed aggregates but no runs: rendering keeps every number."""
    import shutil

    from pipeline.cli import render
    from pipeline.store import Store

    configs("tiny", TINY_EXPERIMENT)
    experiment = experiments.load("tiny")
    runner.run(experiment, store, DebugExecutor())
    render(experiment, store)
    clone = Store.at(tmp_path / "clone", tmp_path / "clone_figs")
    shutil.copytree(store.experiment_dir("tiny"), clone.experiment_dir("tiny"))
    _, missing = render(experiment, clone)
    for name in ("long.csv", "summary.csv", "sources.json"):
        assert (clone.experiment_dir("tiny") / name).read_text() == (store.experiment_dir("tiny") / name).read_text()
    table = (clone.figure_dir("tiny") / "table4.json").read_text()
    assert table == (store.figure_dir("tiny") / "table4.json").read_text()
    assert all(m.startswith("fig5") for m in missing)  # only the media, which live in the run directories
    # Stages the experiment no longer has (the runs of another seed) are no longer reported; the
    # reference policies' evaluations do not depend on the seed of the runs and stay.
    configs("tiny", {**TINY_EXPERIMENT, "seeds": [1]})
    render(experiments.load("tiny"), clone)
    assert set(pd.read_csv(clone.experiment_dir("tiny") / "long.csv")["source"]) == {"reference"}


def pipeline_command(store, *args):
    return [sys.executable, "-m", "pipeline", "run", "tiny", "--results", str(store.root), "--figures",
            str(store.figures), *args]


@pytest.mark.slow
def test_two_pipelines_on_one_results_folder_never_train_a_run_twice(configs, store):
    configs("tiny", {**TINY_EXPERIMENT, "seeds": [0, 1]})
    env = {**os.environ}
    processes = [subprocess.Popen(pipeline_command(store, "--jobs", "1"), env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, text=True) for _ in range(2)]
    codes = [p.wait(timeout=900) for p in processes]
    assert codes == [0, 0], [p.stderr.read() for p in processes]
    experiment = experiments.load("tiny")
    assert all(sessions(store, run.key) == 1 for run in experiment.runs)
    assert all(state == "done" for _, state, _ in runner.plan(experiment, store))


@pytest.mark.slow
def test_killed_pipeline_restarts_without_redoing_work_and_gives_the_same_table(configs, store, tmp_path):
    from pipeline.store import Store

    configs("tiny", {**TINY_EXPERIMENT, "seeds": [0, 1]})
    experiment = experiments.load("tiny")
    clean = Store.at(tmp_path / "clean", tmp_path / "clean_figs")
    runner.run(experiment, clean, DebugExecutor(threads=1))  # the local workers' thread count
    from pipeline.cli import render

    render(experiment, clean)
    process = subprocess.Popen(pipeline_command(store, "--jobs", "2"), stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 600
    while time.time() < deadline and not any(is_done(store.run_dir(r.key)) for r in experiment.runs):
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGKILL)  # the pipeline and its workers
    process.wait()
    finished = {r.key for r in experiment.runs if is_done(store.run_dir(r.key))}
    assert finished and len(finished) < len(experiment.runs)
    assert subprocess.run(pipeline_command(store), stdout=subprocess.DEVNULL).returncode == 0
    assert all(sessions(store, key) == 1 for key in finished)
    ours = json.loads((store.figure_dir("tiny") / "table4.json").read_text())["rows"]
    reference = json.loads((clean.figure_dir("tiny") / "table4.json").read_text())["rows"]
    assert ours == reference
