import os
import signal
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


def _uses_mini(item: pytest.Item) -> bool:
    return "mini" in getattr(item, "fixturenames", ())


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The tests that read the full miniature run go last: it trains in the background meanwhile."""
    items.sort(key=_uses_mini)  # stable: every other test keeps its place


@pytest.fixture(scope="session", autouse=True)
def _mini_in_background(request, tmp_path_factory):
    """Where a session has tests that read the miniature run, start it (``pipeline run
    mini_manyworld``, 25-50 minutes) with the session's first test, so that it trains on the cores
    that the other end-to-end tests leave idle (Slurm's scheduling, pip, single-process runs);
    stopped, with its workers, if the session ends first."""
    if not any(_uses_mini(item) for item in request.session.items):
        yield None
        return
    root = tmp_path_factory.mktemp("mini")
    paths = ["--results", str(root / "results"), "--figures", str(root / "paper_figs")]
    with open(root / "pipeline.log", "w") as log:
        process = subprocess.Popen([sys.executable, "-m", "pipeline", "run", "mini_manyworld", *paths],
                                   stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    yield root, paths, process
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()


@pytest.fixture(scope="session")
def mini(_mini_in_background):
    """One full run of mini_manyworld (the miniature Table 4), then its figures, shared by the
    end-to-end tests."""
    root, paths, process = _mini_in_background
    assert process.wait() == 0, (root / "pipeline.log").read_text()[-3000:]
    done = subprocess.run([sys.executable, "-m", "pipeline", "figures", "mini_manyworld", *paths],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    return root
