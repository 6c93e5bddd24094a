"""The worker runs one stage through the learner's public API and records its outcome."""

import pytest

from tia.config import ConfigError, compose

from pipeline.jobs import Job, ReferencePayload
from pipeline.worker import execute


def reference_job(store, policy: str) -> Job:
    env = {**compose(["env=manyworld"])["env"], "time_limit": 20}
    payload = ReferencePayload(policy=policy, name="in_domain", env=env, episodes=2, episode_seed=3, env_seed=3)
    return Job(key=f"ref_{policy}", payload=payload, results=str(store.root), figures=str(store.figures))


def test_an_evaluation_writes_its_payload_and_summary(store):
    assert execute(reference_job(store, "random"))
    result = store.read_eval("ref_random")
    assert (result["policy"], result["episodes"], result["kind"]) == ("random", 2, "reference")
    assert len(result["returns"]) == 2 and result["mean"] == pytest.approx(sum(result["returns"]) / 2)
    assert store.eval_problem("ref_random") is None


def test_a_failing_stage_records_why_and_raises(store):
    with pytest.raises(ConfigError, match="unknown policy 'oracle'"):
        execute(reference_job(store, "oracle"))
    status = store.read_status("ref_oracle")
    assert status["state"] == "failed" and "unknown policy 'oracle'" in status["error"]
    assert store.eval_problem("ref_oracle") == "missing"
