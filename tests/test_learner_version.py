"""Each method's learner version moves with its numbers.

The pipeline keys a run on its config and its method's entry in ``tia.LEARNER_VERSIONS``, and reuses
a stored run whose key matches. A change to the learner that alters what a method's runs compute
(another loss, another order of random draws) without a bump of its version would silently mix old
runs into new tables. This test records three updates of every method on a fixed seed and batch and
the actions its policy then takes (``learner_fingerprint.json``), and fails when they change while
the method's version stays.

Float rounding is not what it is after: 1 and 2 threads, which sum in other orders, differ by at
most 3e-6 relative, and the tolerance (1e-3) leaves room for another CPU's kernels. Reordering a sum
passes; drawing the noise in another order (TIA's joint filter of 74f3ab6: 60 of its 75 update
metrics moved by more than 1e-3) fails.

After a change that alters a method's numbers on purpose, bump its entry in ``LEARNER_VERSIONS`` and
record it anew: ``.venv/bin/python -m tests.test_learner_version`` records every method whose version
differs from its record and leaves the others' records as they are.
"""

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from tests.agents.helpers import random_batch
from tia import LEARNER_VERSIONS
from tia.agents.agent import Agent
from tia.config import METHODS, load

RECORD = Path(__file__).with_name("learner_fingerprint.json")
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


def test_every_method_has_a_version_and_a_record():
    assert set(LEARNER_VERSIONS) == set(METHODS)
    assert set(json.loads(RECORD.read_text())["methods"]) == set(METHODS)


@pytest.mark.parametrize("method", tuple(METHODS))
def test_the_learners_numbers_are_those_recorded_for_its_version(method):
    record = json.loads(RECORD.read_text())["methods"][method]
    assert record["learner_version"] == LEARNER_VERSIONS[method], (
        f"{method}'s learner version is {LEARNER_VERSIONS[method]!r}, {RECORD.name} was recorded for "
        f"{record['learner_version']!r}: record it anew with `python -m tests.test_learner_version`")
    recorded, now = record["numbers"], fingerprint(method)
    assert now.keys() == recorded.keys(), f"{method} logs other metrics than recorded"
    changed = {name: (recorded[name], now[name]) for name in now
               if not np.isclose(now[name], recorded[name], rtol=RTOL, atol=1e-6)}
    assert not changed, (
        f"{method}'s numbers changed without a new learner version ({len(changed)} metrics, e.g. "
        f"{dict(list(changed.items())[:3])}): stored runs of the old learner would pass for new ones. Bump "
        f"tia.LEARNER_VERSIONS[{method!r}] and record anew with `python -m tests.test_learner_version`, or "
        "restore the arithmetic")


def record_bumped_methods() -> None:
    """Record the methods whose version differs from their record; the others' records stay."""
    records = json.loads(RECORD.read_text())["methods"] if RECORD.exists() else {}
    bumped = [m for m in METHODS if records.get(m, {}).get("learner_version") != LEARNER_VERSIONS[m]]
    for method in bumped:
        records[method] = {"learner_version": LEARNER_VERSIONS[method], "numbers": fingerprint(method)}
    RECORD.write_text(json.dumps({"methods": {m: records[m] for m in METHODS}}, indent=1) + "\n")
    print(f"recorded {', '.join(f'{m} (version {LEARNER_VERSIONS[m]})' for m in bumped) or 'nothing'} in {RECORD}")


if __name__ == "__main__":
    record_bumped_methods()
