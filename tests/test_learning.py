"""Learning test: on ManyWorld without distractors, Dreamer trained on the CPU miniature budget
beats the random policy by a clear margin. It reads the Dreamer-0 runs of the mini_manyworld run
that tests/test_mini_manyworld.py makes, so CI trains them once."""

import json

import pytest

pytestmark = pytest.mark.slow


def test_dreamer_without_distractors_beats_the_random_policy(mini):
    evals = [json.loads(p.read_text()) for p in (mini / "results" / "evals").glob("*.json")]
    random = [e["mean"] for e in evals if e.get("policy") == "random" and e["name"] == "in_domain"
              and e["env"]["distractors"] == 0]
    sources = json.loads((mini / "results" / "mini_manyworld" / "sources.json").read_text())
    dreamer0 = {k for k, v in sources["runs"].items() if v["cell"] == "env.distractors=0,method=dreamer"}
    ours = [e["mean"] for e in evals if e.get("run") in dreamer0 and e["name"] == "in_domain"]
    assert len(ours) == 2 and len(random) == 1
    for value in ours:
        assert value > 1.5 * random[0], (ours, random)
