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
from tests.pipeline.conftest import TINY_BUDGET, TINY_EXPERIMENT, fresh_clone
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


def _train_node(key: str, cell: str = "a"):
    from pipeline.dag import Node
    from pipeline.jobs import TrainPayload
    from tia.config import load

    config = load(["budget=smoke", f"seed={len(key)}", f"agent.horizon={10 if cell == 'a' else 11}"])
    return Node(key, f"train {cell} {key}", [], TrainPayload(config), f"train|{key}", "1")


def test_eta_counts_the_stages_still_to_run_from_the_measured_ones(store):
    from pipeline.dag import Node
    from pipeline.jobs import EvalPayload
    from pipeline.progress import Estimator
    from tia.config import planned_updates
    from tia.rundir import write_metrics

    first, second, third, fourth = (_train_node(k) for k in ("r", "rr", "rrr", "rrrr"))
    other = _train_node("x", cell="b")  # another cell: scaled by planned updates from the measured ones
    payload = EvalPayload("r", "in_domain", {"time_limit": 250}, 4, 0, 0)
    evaluation = Node("e", "evaluate", ["r"], payload, "eval|a", "1")
    nodes = {n.key: n for n in (first, second, third, fourth, other, evaluation)}
    estimator = Estimator(nodes, store, capacity=2)
    assert estimator.remaining(set(), {"r": time.time()}) is None  # nothing measured yet: no guess
    budget = first.payload.config.budget
    updates = planned_updates(budget, 2, 250)
    store.run_dir("r").mkdir(parents=True)
    write_metrics(store.run_dir("r"), [{"env_step": 1500, "updates": updates // 2, "time/wall": 60.0}])
    estimator.timed(evaluation, 10.0)  # 1,000 env steps of evaluation in 10 s
    # Run r is half done after 60 s (120 s in all, 60 to go); three more runs of 120 s each (the
    # one of the other cell scaled by its equal planned updates); the evaluation 10 s. On two jobs:
    # (60 + 4 * 120 + 10) / 2 = 275 s, more than the longest single stage.
    assert estimator.remaining(set(), {"r": time.time()}) == pytest.approx(275.0)
    # Finished stages drop out: with r and the evaluation done, (4 * 120) / 2 = 240 s.
    (store.run_dir("r") / "DONE").write_text(json.dumps({"wall_time_s": 120.0}))
    assert estimator.remaining({"r", "e"}, {}) == pytest.approx(240.0)
    # One job left: never less than the longest remaining stage.
    assert estimator.remaining({"r", "e", "rr", "rrr", "x"}, {}) == pytest.approx(120.0)


def test_planned_updates_follow_the_training_schedule(tmp_path):
    from tests.conftest import tiny_config
    from tia.config import planned_updates
    from tia.train import train

    for overrides in ([], ["budget.steps=1000", "budget.train_every=300", "budget.pretrain=5"]):
        config = tiny_config(*overrides)
        train(config, tmp_path / str(len(overrides)), progress=False)
        done = json.loads((tmp_path / str(len(overrides)) / "DONE").read_text())
        assert planned_updates(config.budget, config.env.action_repeat, config.env.time_limit) == done["updates"]


def test_progress_in_a_log_names_every_stage_when_it_starts_and_ends(configs, store):
    import io

    from pipeline.progress import Progress

    configs("tiny", {**TINY_EXPERIMENT, "cells": TINY_EXPERIMENT["cells"][:1], "references": []})
    experiment = experiments.load("tiny")
    stream = io.StringIO()
    original = Progress.__init__

    def to_stream(self, *args, **kwargs):
        original(self, *args, **{**kwargs, "stream": stream, "interactive": False})

    Progress.__init__ = to_stream
    try:
        runner.run(experiment, store, DebugExecutor())
    finally:
        Progress.__init__ = original
    lines = stream.getvalue().splitlines()
    titles = [node.title for node in runner.dag.build(experiment)]
    for title in titles:
        assert sum(line.startswith("[pipeline] start") and title in line for line in lines) == 1, title
        assert sum(line.startswith("[pipeline] done") and title in line for line in lines) == 1, title
    assert lines[-1].startswith(f"[pipeline] {len(titles)}/{len(titles)} stages done")


def test_progress_counts_the_stages_another_pipeline_finished(configs, store):
    import io
    import threading

    from pipeline.jobs import TRAIN, Job
    from pipeline.progress import Progress
    from pipeline.store import Lock
    from pipeline.worker import execute

    configs("tiny", {**TINY_EXPERIMENT, "cells": TINY_EXPERIMENT["cells"][:1], "references": []})
    experiment = experiments.load("tiny")
    train = next(n for n in runner.dag.build(experiment) if n.kind == TRAIN)
    other = Lock(store.lock_path(train.key))
    assert other.acquire()  # another pipeline process, training the run
    stream, result = io.StringIO(), {}
    original = Progress.__init__
    Progress.__init__ = lambda self, *a, **k: original(self, *a, **{**k, "stream": stream, "interactive": False})
    try:
        thread = threading.Thread(target=lambda: result.update(runner.run(experiment, store, DebugExecutor())))
        thread.start()
        deadline = time.time() + 60
        while "[pipeline] wait" not in stream.getvalue() and time.time() < deadline:
            time.sleep(0.05)
        execute(Job(train.key, train.payload, str(store.root.resolve()), str(store.figures.resolve()), "cpu",
                    threads=1))
        other.release()
        thread.join(timeout=120)
    finally:
        Progress.__init__ = original
    lines = stream.getvalue().splitlines()
    assert not any(line.startswith("[pipeline] start") and train.title in line for line in lines)
    assert sum(line.startswith("[pipeline] done") and f"{train.title} by another pipeline process" in line
               for line in lines) == 1
    assert result["failed"] == {} and lines[-1].startswith(f"[pipeline] {result['total']}/{result['total']} stages")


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
    assert rows["eval|in_domain|env.distractors=0,method=dreamer|seed=0"] == ("to run", "the run it evaluates changed")
    evaluations = [{**TINY_EXPERIMENT["evaluations"][0], "episodes": 2}, TINY_EXPERIMENT["evaluations"][1]]
    configs("tiny", {**TINY_EXPERIMENT, "evaluations": evaluations})
    rows = {node.slot: (state, reason) for node, state, reason in runner.plan(experiments.load("tiny"), store)}
    assert rows["eval|in_domain|env.distractors=0,method=dreamer|seed=0"] == ("to run",
                                                                              "config changed (episodes: 1 -> 2)")
    assert rows["reference|servo|in_domain|manyworld, 0 distractors"] == ("to run", "config changed (episodes: 1 -> 2)")
    assert rows["eval|transfer|env.distractors=0,method=dreamer|seed=0"] == ("done", "")


def test_a_composed_experiment_trains_a_shared_run_once_and_renders_every_member(configs, store, capsys):
    dreamer, tia = TINY_EXPERIMENT["cells"]
    base = {**TINY_EXPERIMENT, "references": [], "evaluations": TINY_EXPERIMENT["evaluations"][:1]}
    configs("first", {**base, "outputs": ["table4"]})
    configs("second", {**base, "outputs": ["fig6"], "cells": [tia]})
    configs("both", {"include": ["first", "second"]})
    folders = ["--results", str(store.root), "--figures", str(store.figures)]
    assert main(["run", "both", "--dry-run", *folders]) == 0
    out = capsys.readouterr().out
    assert "experiment both: 2 runs, 4 stages" in out
    # Per output: the experiment that defines it, its runs and env steps, in all and still to run.
    assert " table4             first                                2       2          1,000          1,000" in out
    assert " fig6               second                               1       1            500            500" in out
    assert main(["run", "both", "--executor", "debug", *folders]) == 0
    capsys.readouterr()
    assert (store.figure_dir("first") / "table4.md").is_file() and (store.figure_dir("second") / "fig6.png").is_file()
    for name in ("first", "second"):  # each member remembers its own slots, as if run alone
        assert main(["status", name, *folders]) == 0
        assert "to run" not in capsys.readouterr().out
        assert json.loads((store.experiment_dir(name) / "manifest.json").read_text())["experiment"] == name
    shared = experiments.load("second").runs[0].key
    assert sessions(store, shared) == 1


def test_a_learner_change_reruns_that_methods_stages_only_and_is_named(configs, store, monkeypatch):
    import tia

    configs("tiny", {**TINY_EXPERIMENT, "cells": TINY_EXPERIMENT["cells"][:1], "references": []})
    runner.run(experiments.load("tiny"), store, DebugExecutor())
    monkeypatch.setitem(tia.LEARNER_VERSIONS, "tia", "next")  # another method's numbers: the Dreamer run stays
    assert {state for node, state, reason in runner.plan(experiments.load("tiny"), store)} == {"done"}
    reason = f"learner changed ({tia.LEARNER_VERSIONS['dreamer']} -> next)"
    monkeypatch.setitem(tia.LEARNER_VERSIONS, "dreamer", "next")
    rows = runner.plan(experiments.load("tiny"), store)
    assert {(node.kind, state, why) for node, state, why in rows} == {("train", "to run", reason),
                                                                       ("evaluate", "to run", reason)}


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


def test_aggregates_outlive_the_raw_runs_while_their_stages_are_current(configs, store, tmp_path, monkeypatch):
    """A fresh clone has the committed aggregates but no runs: rendering keeps every number."""
    import shutil

    from pipeline.cli import render

    spec = {**TINY_EXPERIMENT, "budgets": {"smoke": {"overrides": [*TINY_BUDGET, "budget.media_every=500"]}}}
    configs("tiny", spec)
    experiment = experiments.load("tiny")
    runner.run(experiment, store, DebugExecutor())
    assert render(experiment, store)[1] == []
    clone = fresh_clone(store, tmp_path)
    missing = render(experiment, clone).missing
    for name in ("long.csv", "summary.csv", "sources.json"):
        assert (clone.experiment_dir("tiny") / name).read_text() == (store.experiment_dir("tiny") / name).read_text()
    assert missing == []  # the reconstruction figure too: the aggregates keep a copy of each cell's media
    for name in ("table4.json", "fig5.json", "fig5.png"):
        assert (clone.figure_dir("tiny") / name).read_bytes() == (store.figure_dir("tiny") / name).read_bytes()
    # Aggregates none of whose runs the experiment still has (another seed, another learner version),
    # and nothing of its own to replace them: every number stays, and none is drawn as the experiment's.
    committed = {path: path.read_bytes() for path in clone.experiment_dir("tiny").rglob("*") if path.is_file()}
    configs("tiny", {**spec, "seeds": [1]})
    written, missing, _, superseded = render(experiments.load("tiny"), clone)
    assert written == [] and len(missing) == len(spec["outputs"])
    assert superseded == "of other settings than the experiment has now"
    assert all(f"are {superseded}; kept as they are" in line for line in missing)
    import tia

    configs("tiny", spec)
    versions = ", ".join(sorted({tia.LEARNER_VERSIONS[method] for method in ("dreamer", "tia")}))
    for method in ("dreamer", "tia"):
        monkeypatch.setitem(tia.LEARNER_VERSIONS, method, "next")
    written, missing, _, _ = render(experiments.load("tiny"), clone)
    assert written == [] and f"of learner version {versions}, and this checkout trains version next" in missing[0]
    assert {path: path.read_bytes() for path in clone.experiment_dir("tiny").rglob("*") if path.is_file()} == committed
    # Once a run of its own has finished, it replaces them: the table shows the experiment as it is now.
    run = experiments.load("tiny").runs[0]
    shutil.copytree(store.run_dir(experiment.runs[0].key), clone.run_dir(run.key))
    render(experiments.load("tiny"), clone)
    runs = set(pd.read_csv(clone.experiment_dir("tiny") / "long.csv")["run"].dropna())
    assert runs == {run.key}


def test_only_missing_trains_what_the_aggregates_lack_and_keeps_their_numbers(configs, store, tmp_path, monkeypatch):
    """A fresh clone after a change to one method's learner version: --only-missing trains that
    method's runs and keeps the other's committed numbers; without it, every stage runs."""
    import tia
    from pipeline.cli import render

    configs("tiny", {**TINY_EXPERIMENT, "references": []})
    runner.run(experiments.load("tiny"), store, DebugExecutor())
    render(experiments.load("tiny"), store)
    clone = fresh_clone(store, tmp_path)
    assert {state for _, state, _ in runner.plan(experiments.load("tiny"), clone)} == {"to run"}
    assert {state for _, state, _ in runner.plan(experiments.load("tiny"), clone, only_missing=True)} == {"held"}

    monkeypatch.setitem(tia.LEARNER_VERSIONS, "tia", "next")
    experiment = experiments.load("tiny")
    dreamer, new_tia = (next(r.key for r in experiment.runs if r.config.method.name == m) for m in ("dreamer", "tia"))
    rows = runner.plan(experiment, clone, only_missing=True)
    assert {(node.learner, state) for node, state, _ in rows} == {(tia.LEARNER_VERSIONS["dreamer"], "held"),
                                                                   ("next", "to run")}
    assert all(reason == f"its numbers are in {clone.experiment_dir('tiny')}" for _, state, reason in rows
               if state == "held")
    result = runner.run(experiment, clone, DebugExecutor(), only_missing=True)
    assert result["failed"] == {} and result["done"] == len(rows)
    assert is_done(clone.run_dir(new_tia)) and not clone.run_dir(dreamer).exists()
    render(experiment, clone)
    ours, theirs = (pd.read_csv(s.experiment_dir("tiny") / "long.csv") for s in (clone, store))
    assert set(ours["run"].dropna()) == {dreamer, new_tia}
    held_rows = ours[ours["run"] == dreamer].reset_index(drop=True)
    pd.testing.assert_frame_equal(held_rows, theirs[theirs["run"] == dreamer].reset_index(drop=True))
    # A new evaluation of a held run reads its checkpoint, which the clone lacks: that run trains again.
    more = [*TINY_EXPERIMENT["evaluations"], {"name": "more", "episodes": 1, "env": {"distractors": 2}}]
    configs("tiny", {**TINY_EXPERIMENT, "references": [], "evaluations": more})
    states = {node.key: state for node, state, _ in runner.plan(experiments.load("tiny"), clone, only_missing=True)}
    assert states[dreamer] == "to run" and states[new_tia] == "done"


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
