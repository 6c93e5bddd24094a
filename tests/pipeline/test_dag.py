"""The DAG of an experiment: one training stage per run, its evaluations after it, each reference
policy once per evaluation env."""

from pipeline import dag, experiments
from pipeline.jobs import EVAL, REFERENCE, TRAIN, EvalPayload

from tests.pipeline.conftest import TINY_EXPERIMENT


def test_every_run_is_trained_then_evaluated_and_references_are_shared(configs):
    configs("tiny", {**TINY_EXPERIMENT, "seeds": [0, 1], "evaluation_seed": 7})
    experiment = experiments.load("tiny")
    nodes = dag.build(experiment)
    by_kind = {kind: [n for n in nodes if n.kind == kind] for kind in (TRAIN, EVAL, REFERENCE)}
    assert len(by_kind[TRAIN]) == 4 and len(by_kind[EVAL]) == 4 * 2
    # random and servo, on in-domain 0 and 1 distractors and on the shared 3-distractor transfer env
    assert len(by_kind[REFERENCE]) == 2 * 3
    runs = {run.key: run for run in experiment.runs}
    for node in by_kind[EVAL]:
        payload = node.payload
        assert isinstance(payload, EvalPayload) and node.deps == [payload.run]
        run = runs[payload.run]
        # the run's seed builds the env (its training videos), the experiment's seed draws the episodes
        assert (payload.env_seed, payload.episode_seed) == (run.seed, 7)
        expected = 3 if payload.name == "transfer" else run.config.env.distractors
        assert payload.env["distractors"] == expected
    assert len({n.key for n in nodes}) == len(nodes)
    assert {n.key for n in dag.build(experiments.load("tiny"))} == {n.key for n in nodes}  # stable keys
