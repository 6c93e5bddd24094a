"""Learning test: two of the miniature's own runs (seed 0 of Dreamer without distractors and of TIA
with 1), trained at its settings and budget, beat the random policy on the same env by a clear
margin. They are runs of the committed miniature (same keys), so its committed aggregates say what
they reached on the machine that made them: 221.2 and 223.1 in-domain, the random policy 92.4."""

import json

import pytest

from pipeline import experiments
from tests.conftest import LEARNED_CELLS, REPO

pytestmark = [pytest.mark.slow, pytest.mark.longest]


def test_dreamer_and_tia_beat_the_random_policy_at_the_miniatures_budget(mini_learned):
    evals = [json.loads(p.read_text()) for p in (mini_learned / "evals").glob("*.json")]
    random = {e["env"]["distractors"]: e["mean"] for e in evals if e.get("policy") == "random"}
    sources = json.loads((mini_learned / "mini_learned" / "sources.json").read_text())["runs"]
    committed = json.loads((REPO / "results" / "mini_manyworld" / "sources.json").read_text())["runs"]
    assert set(sources) <= set(committed)  # the miniature's runs, not look-alikes
    cells = {key: committed[key]["cell"] for key in sources}
    learned = [run.cell for run in experiments.load("mini_manyworld").runs if run.seed == 0
               and (run.cell_values["method"], run.cell_values["env.distractors"]) in LEARNED_CELLS]
    assert sorted(cells.values()) == sorted(learned)  # the miniature's cells as it names them, TIA's model too
    ours = [e for e in evals if e.get("run") in sources]
    assert len(ours) == 2 and sorted(random) == [0, 1]
    for e in ours:
        assert e["mean"] > 1.5 * random[e["env"]["distractors"]], (cells[e["run"]], e["mean"], random)
