"""The long table: one order of rows wherever they come from, and its summary over seeds."""

import json
import shutil

import pandas as pd
import pytest

from tia.returns import mean_std

from pipeline import dag
from pipeline.aggregate import COLUMNS, final_returns, summary, write
from pipeline.experiments import load
from pipeline.jobs import EVAL, TRAIN
from pipeline.stats import iqm


def long_table(rows: list[dict]) -> pd.DataFrame:
    return pd.DataFrame(rows).reindex(columns=COLUMNS)


def test_the_summary_takes_each_runs_final_evaluation_return_over_seeds():
    rows = [{"cell": "tia", "method": "tia", "seed": seed, "source": "eval", "eval": "in_domain", "step": 100,
             "metric": "return", "value": value} for seed, value in enumerate([10.0, 20.0, 30.0, 60.0])]
    rows += [{"cell": "tia", "method": "tia", "seed": 0, "source": "eval", "eval": "in_domain", "step": 100,
              "metric": "return_std", "value": 5.0},  # a std over episodes is not a return
             {"cell": "tia", "method": "tia", "seed": 0, "source": "train", "eval": None, "step": 50,
              "metric": "return", "value": 999.0},  # an in-training evaluation is not the final one
             {"cell": "tia", "method": "tia", "seed": 0, "source": "eval", "eval": "transfer", "step": 100,
              "metric": "return", "value": 7.0}]
    frame = long_table(rows)
    assert sorted(final_returns(frame)["value"]) == [7.0, 10.0, 20.0, 30.0, 60.0]
    table = summary(frame, seeds=5).set_index("eval")
    in_domain, transfer = table.loc["in_domain"], table.loc["transfer"]
    mean, std = mean_std([10.0, 20.0, 30.0, 60.0])
    assert (in_domain["n"], in_domain["N"]) == (4, 5)  # one seed is missing
    assert in_domain["mean"] == pytest.approx(mean) and in_domain["std"] == pytest.approx(std)
    assert in_domain["iqm"] == pytest.approx(iqm([10.0, 20.0, 30.0, 60.0]))
    assert in_domain["iqm_ci_low"] <= in_domain["iqm"] <= in_domain["iqm_ci_high"]
    assert transfer["n"] == 1 and transfer["mean"] == 7.0


def test_no_aggregate_holds_reference_policies_alone(store):
    # mini_manyworld's reference stages are manyworld's too: running the miniature must not give the
    # paper-size experiment an aggregate without a single run of its own.
    experiment = load("manyworld", ["budget=smoke"])
    references = [node for node in dag.build(experiment) if node.kind not in (TRAIN, EVAL)]
    assert references and experiment.runs
    for node in references:
        store.eval_path(node.key).parent.mkdir(parents=True, exist_ok=True)
        store.eval_path(node.key).write_text(json.dumps({"mean": 1.0, "returns": [1.0, 2.0]}))
    assert write(experiment, store) is None
    assert not store.experiment_dir(experiment.output_name).exists()
    run_dir = store.run_dir(experiment.runs[0].key)
    run_dir.mkdir(parents=True)
    for name in ("DONE", "provenance.json"):
        (run_dir / name).write_text("{}")
    (run_dir / "metrics.jsonl").write_text(json.dumps({"env_step": 10, "eval/return": 5.0}) + "\n")
    long = pd.read_csv(write(experiment, store))
    assert set(long["source"]) == {"train", "reference"}


def test_rows_kept_from_the_aggregates_take_their_stages_place(store):
    # On a fresh clone some stages live only in the committed aggregates and the rerun ones come
    # from the store; the file must not depend on which came from where.
    experiment = load("mini_manyworld", ["budget=smoke"])
    for i, run in enumerate(experiment.runs):
        run_dir = store.run_dir(run.key)
        run_dir.mkdir(parents=True)
        for name in ("DONE", "provenance.json"):
            (run_dir / name).write_text("{}")
        (run_dir / "metrics.jsonl").write_text(json.dumps({"env_step": 10, "eval/return": float(i)}) + "\n")
    for i, node in enumerate(n for n in dag.build(experiment) if n.kind != TRAIN):
        store.eval_path(node.key).parent.mkdir(parents=True, exist_ok=True)
        store.eval_path(node.key).write_text(json.dumps({"mean": float(i), "returns": [float(i), i + 1.0]}))
    long_csv = write(experiment, store)
    complete = {name: (long_csv.parent / name).read_bytes() for name in ("long.csv", "summary.csv")}
    shutil.rmtree(store.run_dir(experiment.runs[0].key))  # its rows are now only in the aggregates
    store.eval_path(next(n for n in dag.build(experiment) if n.kind != TRAIN).key).unlink()
    write(experiment, store)
    assert {name: (long_csv.parent / name).read_bytes() for name in complete} == complete


def test_the_sources_name_the_machines_that_trained_each_run(store):
    experiment = load("mini_manyworld", ["budget=smoke"])
    cpu = {"cpu": "AMD EPYC", "cpu_capability": "AVX512"}
    sessions = [[{"device": "cpu", "machine": cpu}, {"device": "cpu", "machine": {**cpu, "host": "other"}}],
                [{"device": "cpu", "machine": {}}, {"device": "cuda", "machine": {**cpu, "gpu": "NVIDIA H100"}}],
                [{"device": "cpu", "machine": {"cpu": "Intel(R) Xeon(R) Processor"}}]]  # before cpu_capability
    for run, its_sessions in zip(experiment.runs, sessions):
        run_dir = store.run_dir(run.key)
        run_dir.mkdir(parents=True)
        (run_dir / "DONE").write_text("{}")
        (run_dir / "provenance.json").write_text(json.dumps({"sessions": its_sessions}))
        (run_dir / "metrics.jsonl").write_text(json.dumps({"env_step": 10, "eval/return": 5.0}) + "\n")
    write(experiment, store)
    runs = json.loads((store.experiment_dir(experiment.output_name) / "sources.json").read_text())["runs"]
    assert [runs[run.key]["machines"] for run in experiment.runs[:3]] == [
        ["AMD EPYC (AVX512)"], ["NVIDIA H100"], ["Intel(R) Xeon(R) Processor"]]


def test_a_training_time_evaluation_keeps_the_spread_of_its_episodes(store):
    # Fig. 6's convergence check sets a curve's move against the noise of its evaluations.
    experiment = load("mini_manyworld", ["budget=smoke"])
    run_dir = store.run_dir(experiment.runs[0].key)
    run_dir.mkdir(parents=True)
    for name in ("DONE", "provenance.json"):
        (run_dir / name).write_text("{}")
    lines = [{"env_step": 10, "eval/return": 2.0, "eval/returns": [1.0, 2.0, 3.0], "eval/episodes": 3},
             {"env_step": 20, "train/return": 4.0}]
    (run_dir / "metrics.jsonl").write_text("".join(json.dumps(line) + "\n" for line in lines))
    long = pd.read_csv(write(experiment, store))
    train = long[long["source"] == "train"].set_index(["step", "metric"])["value"]
    assert train[(10, "eval/return_std")] == pytest.approx(mean_std([1.0, 2.0, 3.0])[1])
    assert (20, "eval/return_std") not in train.index  # a line without an evaluation has none
