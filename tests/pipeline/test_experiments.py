import pytest

from pipeline import experiments
from pipeline.experiments import ExperimentError
from tia.config import load
from tests.pipeline.conftest import TINY_BUDGET, TINY_EXPERIMENT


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
    ({"cells": [{"method": "planet"}]}, [],
     "unknown method preset 'planet'; valid choices: dreamer, dreamerv2, inverse, tia, tia_v2"),
    ({"cells": [{"method": "dreamer", "env.distractors": 9}]}, [], "'env.distractors' must be in 0..3"),
    ({"references": ["oracle"]}, [], "unknown reference policy 'oracle'; valid choices: random, servo"),
    ({"cells": [{"method": "dreamer", "env": "dmc", "env.background": "video",
                 "env.video_source": "/no/such/folder"}], "references": []}, [],
     "'env.video_source': video folder /no/such/folder does not exist"),
    ({"overrides": ["budget.steps=900"]}, [],
     "overrides: 'budget.steps=900' would change every budget, budget=smoke included; put it under "
     "budgets.smoke.overrides"),
    ({}, ["seeds=[]"], "'seeds' must be a non-empty list"),
    ({}, ["seeds=[true]"], "'seeds' must be a non-empty list of integers, got [True]"),
    ({}, ["evaluation_seed=x"], "'evaluation_seed' must be an integer, got 'x'"),
    ({"evaluations": [{"name": "in_domain", "episodes": "ten"}]}, [],
     "evaluation 'in_domain': 'episodes' must be a positive integer, got 'ten'"),
    ({"evaluations": [{"name": "in_domain", "episodes": 0}]}, [], "'episodes' must be a positive integer, got 0"),
    ({"slurm": {"timeout": 5}}, [], "unknown slurm key 'timeout'; valid keys: timeout_min, cpus_per_task"),
    ({"slurm": {"timeout_min": 0}}, [], "slurm key 'timeout_min' must be an integer >= 1, got 0"),
    ({"slurm": {"mem_gb": "8G"}}, [], "slurm key 'mem_gb' must be an integer >= 1, got '8G'"),
    ({"slurm": {"gpus_per_node": True}}, [], "slurm key 'gpus_per_node' must be an integer >= 0, got True"),
    ({"slurm": {"partition": 3}}, [], "slurm key 'partition' must be a string, got 3"),
    ({"slurm": {"partition": "gpu", "max_num_timeout": 0}}, [], None),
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


def test_a_composed_experiment_runs_its_members_union_once_and_passes_overrides_on(configs):
    dreamer, tia = TINY_EXPERIMENT["cells"]
    configs("first", TINY_EXPERIMENT)
    configs("second", {**TINY_EXPERIMENT, "outputs": ["fig6"], "cells": [tia, {**tia, "env.distractors": 2}]})
    configs("both", {"description": "both", "include": ["first", "second"]})
    configs("all", {"include": ["both", "first"]})
    both = experiments.load("both")
    assert [part.name for part in both.parts] == ["first", "second"]
    assert both.outputs == ["table4", "fig6", "fig8", "fig5"]
    # The TIA run both members list trains once.
    assert len(both.runs) == 3 and {r.key for r in both.runs} == {r.key for p in both.parts for r in p.runs}
    # Nested composition flattens, each member once.
    assert [part.name for part in experiments.load("all").parts] == ["first", "second"]
    variant = experiments.load("both", ["seeds=[4]", "budget.steps=750"])
    assert [part.output_name for part in variant.parts] == ["first+seeds-4+budget.steps-750",
                                                           "second+seeds-4+budget.steps-750"]
    assert {(r.seed, r.config.budget.steps) for r in variant.runs} == {(4, 750)}
    assert experiments.load("first").parts == [experiments.load("first")]


@pytest.mark.parametrize("spec, message", [
    ({"include": ["loop"]}, "experiment 'loop' includes itself: loop -> loop"),
    ({"include": ["nope"]}, "experiment 'loop' includes 'nope': unknown experiment 'nope'; valid choices:"),
    ({"include": []}, "'include' must be a non-empty list of experiment names"),
    ({"include": ["smoke_manyworld"], "seeds": [0]},
     "a composed experiment (with 'include') holds only description, include; 'seeds' belongs in the experiments"),
])
def test_bad_compositions_fail_before_any_work(configs, spec, message):
    configs("loop", spec)
    with pytest.raises(ExperimentError) as error:
        experiments.load("loop")
    assert message in str(error.value)


def test_a_budget_entry_sets_seeds_and_overrides_unless_the_command_line_does(configs):
    configs("scaled", {**TINY_EXPERIMENT, "budget": "paper", "seeds": [0, 1, 2],
                       "budgets": {"smoke": {"seeds": [7], "episodes": 3, "overrides": ["agent.horizon=5"]}}})
    paper = experiments.load("scaled")
    assert [r.seed for r in paper.runs[:3]] == [0, 1, 2] and [e.episodes for e in paper.evaluations] == [1, 1]
    smoke = experiments.load("scaled", ["budget=smoke"])
    assert {r.seed for r in smoke.runs} == {7} and {r.config.agent.horizon for r in smoke.runs} == {5}
    assert [(e.name, e.episodes) for e in smoke.evaluations] == [("in_domain", 3), ("transfer", 3)]
    assert "agent.horizon=5" in smoke.overrides  # named in the captions
    assert {r.seed for r in experiments.load("scaled", ["budget=smoke", "seeds=[3]"]).runs} == {3}


def test_an_experiments_own_schedule_leaves_the_other_budgets_theirs(configs):
    configs("scaled", {**TINY_EXPERIMENT, "budget": "mini", "budgets": {"mini": {"overrides": ["budget.steps=900"]}}})
    assert {r.config.budget.steps for r in experiments.load("scaled").runs} == {900}
    smoke = experiments.load("scaled", ["budget=smoke"])
    assert {r.config.budget.steps for r in smoke.runs} == {3000}  # configs/budget/smoke.yaml's


@pytest.mark.parametrize("budgets, message", [
    ({"gpu": {"seeds": [0]}}, "unknown budget 'gpu'; valid choices: cpu, mini, paper, smoke"),
    ({"smoke": {"steps": 10}}, "budgets.smoke: unknown key 'steps'; valid keys: seeds, episodes, overrides"),
])
def test_bad_budget_entries_name_the_valid_choices(configs, budgets, message):
    configs("scaled", {**TINY_EXPERIMENT, "budgets": budgets})
    with pytest.raises(ExperimentError) as error:
        experiments.load("scaled")
    assert message in str(error.value)


def test_an_extending_experiment_trains_the_others_runs_and_states_the_rest_itself(configs):
    base = {**TINY_EXPERIMENT, "budgets": {"smoke": {"seeds": [0, 1], "overrides": TINY_BUDGET},
                                           "mini": {"overrides": ["budget.steps=900"]}}}
    configs("base", base)
    configs("same", {"description": "same runs", "outputs": ["table4"], "extends": "base",
                     "cells": [base["cells"][1]], "evaluations": [{"name": "in_domain", "episodes": 2}]})
    parent, child = experiments.load("base"), experiments.load("same")
    assert [r.key for r in child.runs] == [r.key for r in parent.runs if r.labels["method"] == "tia"]
    assert child.budget == "smoke" and child.seeds == [0, 1] and child.outputs == ["table4"]
    assert [(e.name, e.episodes) for e in child.evaluations] == [("in_domain", 2)]  # its own, not the base's
    assert {r.config.budget.steps for r in experiments.load("same", ["budget=mini"]).runs} == {900}

    # Its own overrides follow the ones taken; its budgets entry replaces the one taken for that budget.
    configs("longer", {"description": "longer", "outputs": ["table4"], "extends": "same", "cells": base["cells"],
                       "overrides": ["agent.horizon=5"], "budgets": {"mini": {"overrides": ["budget.steps=1200"]}}})
    longer = experiments.load("longer", ["budget=mini"])
    assert {(r.config.agent.horizon, r.config.model.width, r.config.budget.steps) for r in longer.runs} == {
        (5, 0.25, 1200)}
    assert {r.seed for r in experiments.load("longer").runs} == {0, 1}  # smoke's entry still the base's


@pytest.mark.parametrize("spec, message", [
    ({"extends": "loop"}, "experiment 'loop' extends itself: loop -> loop"),
    ({"extends": "nope"}, "experiment 'loop' extends 'nope': unknown experiment 'nope'; valid choices:"),
    ({"extends": ["smoke_manyworld"]}, "'extends' must name one experiment, got ['smoke_manyworld']; valid choices:"),
    ({"extends": "paper_manyworld"}, "extends 'paper_manyworld', a composed experiment (with 'include')"),
])
def test_bad_extensions_fail_before_any_work(configs, spec, message):
    configs("loop", {**TINY_EXPERIMENT, **spec})
    with pytest.raises(ExperimentError) as error:
        experiments.load("loop")
    assert message in str(error.value)


@pytest.mark.parametrize("name, outputs", [
    ("paper_dmc", {"table3", "fig1", "fig5", "fig6", "fig8", "fig9a", "fig9b", "fig9c", "fig10", "fig11", "fig12",
                   "text_ttest"}),
    ("paper_manyworld", {"table4", "fig6", "fig8", "fig5"}),
])
def test_the_paper_level_experiments_name_every_output_of_their_benchmark(name, outputs):
    experiment = experiments.load(name)
    assert outputs <= set(experiment.outputs)
    assert {part.name for part in experiments.load("paper").parts} >= {part.name for part in experiment.parts}
    # Dreamer-Inverse is in the ManyWorld and DMC panels of Fig. 6, as in the paper.
    fig6 = [part for part in experiment.parts if "fig6" in part.outputs]
    assert {"dreamer", "tia", "inverse"} <= {r.labels["method"] for part in fig6 for r in part.runs}


def test_the_dmc_miniature_keeps_every_outputs_cells_at_two_seeds_and_a_quarter_of_every_width():
    paper, cpu = experiments.load("paper_dmc"), experiments.load("paper_dmc", ["budget=cpu"])
    schedule = load(["env=dmc", "budget=cpu"]).budget  # configs/budget/cpu.yaml, no member changes it
    for part, miniature in zip(paper.parts, cpu.parts, strict=True):
        assert {r.cell for r in miniature.runs} == {r.cell for r in part.runs}, part.name
        assert {r.seed for r in miniature.runs} == ({0} if part.name == "dmc_failures" else {0, 1})
        assert all((r.config.model.width_scale, r.config.budget) == (0.25, schedule) for r in miniature.runs)
    # Fig. 1's grid keeps its three widths; the budget's scale shrinks all of them.
    capacity = next(part for part in cpu.parts if part.name == "model_capacity")
    assert sorted({r.config.model.width for r in capacity.runs}) == [0.5, 1.0, 2.0]


def test_the_atari_miniature_keeps_fig7s_structure_at_minutes_per_run():
    paper, cpu = experiments.load("paper_atari"), experiments.load("paper_atari", ["budget=cpu"])
    cells = {(r.labels["task"], r.labels["method"]) for r in cpu.runs}
    assert cells == {(r.labels["task"], r.labels["method"]) for r in paper.runs} and len(cells) == 6
    assert len(cpu.runs) == 12  # two seeds of each cell; Fig. 4's Robotank run is atari's seed 0
    for run in cpu.runs:  # budget=cpu on Atari (configs/budget_env/atari_cpu.yaml), not V1's DMC schedule
        assert (run.config.budget.steps, run.config.env.time_limit, run.config.model.width) == (40000, 10000, 0.25)


def test_manyworld_colours_evaluates_manyworld_cpus_runs_with_recoloured_distractors():
    from pipeline.dag import eval_env

    cpu = {run.slot: run.key for run in experiments.load("manyworld_cpu").runs}
    colours = experiments.load("manyworld_colours")
    assert colours.runs and all(cpu[run.slot] == run.key for run in colours.runs)
    envs = {e.name: eval_env(colours.runs[0].config, e) for e in colours.evaluations}
    # The default colours stay out of the env (and so of the evaluation keys), as in manyworld_cpu.
    assert [env.get("distractor_colours") for env in envs.values()] == [
        None, None, ["yellow", "green", "green"], ["yellow", "purple"]]
    assert [env["distractors"] for env in envs.values()] == [2, 3, 3, 2]
