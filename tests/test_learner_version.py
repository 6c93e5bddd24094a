"""The learner version moves with the learner's numbers.

The pipeline keys a run on its config and ``tia.LEARNER_VERSION``, and reuses a stored run whose key
matches. A change to the learner that alters what a run computes (another loss, another order of
random draws) without a bump of the version would silently mix old runs into new tables. This test
records three updates of every method on a fixed seed and batch and the actions its policy then
takes (``learner_fingerprint.json``), and fails when they change while the version stays.

Float rounding is not what it is after: 1 and 2 threads, which sum in other orders, differ by at
most 3e-6 relative, and the tolerance (1e-3) leaves room for another CPU's kernels. Reordering a sum
passes; drawing the noise in another order (TIA's joint filter of 74f3ab6: 60 of its 75 update
metrics moved by more than 1e-3) fails.

After a change that alters the numbers on purpose, bump ``LEARNER_VERSION`` and record anew:
``.venv/bin/python -m tests.test_learner_version``.
"""

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from tests.agents.helpers import random_batch
from tia import LEARNER_VERSION
from tia.agents.agent import Agent
from tia.config import load

RECORD = Path(__file__).with_name("learner_fingerprint.json")
METHODS = ("dreamer", "tia", "inverse", "dreamerv2", "tia_v2")
RTOL = 1e-3
UPDATES = 3
ACTS = (True, True, False)  # collecting twice, then evaluating


def fingerprint(method: str) -> dict[str, float]:
    """The metrics of the first updates of a narrow agent on one random batch, from seed 0, and its
    actions on the next random frames."""
    v2 = method in ("dreamerv2", "tia_v2")
    overrides = ["env=atari", "model.width=0.125"] if v2 else ["model.width=0.25", "agent.imagine_starts=32"]
    channels, action_dim = (1, 18) if v2 else (3, 2)
    torch.manual_seed(0)
    agent = Agent(load([f"method={method}", *overrides]), (32, 32, channels), action_dim)
    data = random_batch(action_dim=action_dim, channels=channels, one_hot=v2)
    numbers = {f"{update}/{name}": float(value)
               for update in range(UPDATES) for name, value in agent.update(data).items()}
    frames = np.random.default_rng(1).integers(0, 256, (len(ACTS), 32, 32, channels), dtype=np.uint8)
    state = agent.initial_policy_state()  # then the policy, which collects a run's data
    for step, explore in enumerate(ACTS):
        action, state = agent.act(frames[step], state, explore)
        numbers.update({f"act{step}/{i}": float(value) for i, value in enumerate(action)})
    return numbers


@pytest.mark.parametrize("method", METHODS)
def test_the_learners_numbers_are_those_recorded_for_its_version(method):
    record = json.loads(RECORD.read_text())
    assert record["learner_version"] == LEARNER_VERSION, (
        f"LEARNER_VERSION is {LEARNER_VERSION!r}, {RECORD.name} was recorded for {record['learner_version']!r}: "
        "record it anew with `python -m tests.test_learner_version`")
    recorded, now = record["methods"][method], fingerprint(method)
    assert now.keys() == recorded.keys(), f"{method} logs other metrics than recorded"
    changed = {name: (recorded[name], now[name]) for name in now
               if not np.isclose(now[name], recorded[name], rtol=RTOL, atol=1e-6)}
    assert not changed, (
        f"{method}'s numbers changed without a new LEARNER_VERSION ({len(changed)} metrics, e.g. "
        f"{dict(list(changed.items())[:3])}): stored runs of the old learner would pass for new ones. Bump "
        "tia.LEARNER_VERSION and record anew with `python -m tests.test_learner_version`, or restore the arithmetic")


if __name__ == "__main__":
    RECORD.write_text(json.dumps({"learner_version": LEARNER_VERSION,
                                  "methods": {method: fingerprint(method) for method in METHODS}}, indent=1) + "\n")
    print(f"recorded {RECORD} for learner version {LEARNER_VERSION}")
