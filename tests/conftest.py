import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest
import torch

from tia.config import Config, load

#: A tiny ManyWorld run: 2 episodes of prefill, a few updates of a narrow model.
TINY = ["budget=smoke", "budget.steps=750", "model.width=0.25", "agent.eval_samples=4", "threads=1"]


def tiny_config(*overrides: str) -> Config:
    return load([*TINY, *overrides])


@pytest.fixture(autouse=True)
def _seeded():
    torch.manual_seed(0)
