import os
import subprocess
import sys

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


@pytest.fixture(scope="session")
def mini(tmp_path_factory):
    """One full run of mini_manyworld (the miniature Table 4), shared by the end-to-end tests."""
    root = tmp_path_factory.mktemp("mini")
    paths = ["--results", str(root / "results"), "--figures", str(root / "paper_figs")]
    for command in (["run", "mini_manyworld"], ["figures", "mini_manyworld"]):
        done = subprocess.run([sys.executable, "-m", "pipeline", *command, *paths], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr[-3000:]
    return root
