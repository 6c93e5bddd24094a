import pytest

from pipeline import experiments
from pipeline.experiments import ExperimentError
from tests.pipeline.conftest import TINY_EXPERIMENT


def test_grid_and_cells_expand_into_runs_with_stable_keys(configs):
    configs("grid", {**TINY_EXPERIMENT, "cells": [], "seeds": [0, 1],
                     "grid": {"method": ["dreamer", "tia"], "env.distractors": [1, 2]}})
    experiment = experiments.load("grid")
    assert len(experiment.runs) == 8
    assert len({run.key for run in experiment.runs}) == 8
    assert [run.key for run in experiments.load("grid").runs] == [run.key for run in experiment.runs]
    tia = [r for r in experiment.runs if r.labels["method"] == "tia"]
    # TIA cells get the paper's Table 2 values for their domain.
    assert {(r.labels["distractors"], r.labels["lambda_radv"], r.labels["lambda_os"]) for r in tia} == {
        (1, 600.0, 2.0), (2, 150.0, 2.0)}


def test_changing_one_value_changes_only_its_dependants(configs):
    configs("a", TINY_EXPERIMENT)
    configs("b", {**TINY_EXPERIMENT, "cells": [TINY_EXPERIMENT["cells"][0],
                                              {"method": "tia", "env.distractors": 2}]})
    a, b = experiments.load("a"), experiments.load("b")
    assert a.runs[0].key == b.runs[0].key  # shared run: trained once for both experiments
    assert a.runs[1].key != b.runs[1].key
    # Execution settings and command-line budget changes: keys follow the config only.
    assert experiments.load("a", ["threads=2"]).runs[0].key == a.runs[0].key
    assert experiments.load("a", ["budget.steps=750"]).runs[0].key != a.runs[0].key
    assert [r.seed for r in experiments.load("a", ["seeds=[3,4]"]).runs] == [3, 4, 3, 4]
    # Command-line variants get their own aggregates and figures, never the experiment's own.
    assert a.output_name == "a"
    assert experiments.load("a", ["budget=smoke", "seeds=[3,4]"]).output_name == "a+budget-smoke+seeds-3_4"


@pytest.mark.parametrize("spec, overrides, message", [
    ({}, [], None),
    ({"cells": [], "grid": {}}, [], "expands to no runs"),
    ({"colour": 1}, [], "unknown key 'colour'; valid keys: description, outputs"),
    ({"cells": [{"method": "planet"}]}, [], "unknown method preset 'planet'; valid choices: dreamer, inverse, tia"),
    ({"cells": [{"method": "dreamer", "env.distractors": 9}]}, [], "'env.distractors' must be in 0..3"),
    ({"references": ["oracle"]}, [], "unknown reference policy 'oracle'; valid choices: random, servo"),
    ({"cells": [{"method": "dreamer", "env": "dmc", "env.background": "video",
                 "env.video_source": "/no/such/folder"}], "references": []}, [],
     "'env.video_source': video folder /no/such/folder does not exist"),
    ({}, ["seeds=[]"], "'seeds' must be a non-empty list"),
    ({}, ["agent.horizn=3"], "unknown config key 'agent.horizn'"),
    ({}, ["method=tia,dreamer"], "'method=tia,dreamer' is a sweep: put the values in the experiment file's grid"),
])
def test_bad_experiments_fail_before_any_work_with_the_valid_choices(configs, spec, overrides, message):
    name = configs("bad", {**TINY_EXPERIMENT, **spec})
    if message is None:
        experiments.load(name, overrides)
        return
    with pytest.raises(ExperimentError) as error:
        experiments.load(name, overrides)
    assert message in str(error.value)


def test_unknown_experiment_lists_the_valid_ones(configs):
    with pytest.raises(ExperimentError, match="unknown experiment 'nope'; valid choices: .*smoke_manyworld"):
        experiments.load("nope")
