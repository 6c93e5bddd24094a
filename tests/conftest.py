import os
import shutil
import subprocess
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest
import torch
import yaml

from tia.config import Config, load

REPO = Path(__file__).resolve().parents[1]

#: A tiny ManyWorld run: 2 episodes of prefill, a few updates of a narrow model.
TINY = ["budget=smoke", "budget.steps=750", "model.width=0.25", "agent.eval_samples=4", "threads=1"]

#: The miniature's runs that the learning test trains at the miniature's own budget: seed 0 of these
#: cells (method, distractors), one per method.
LEARNED_CELLS = [("dreamer", 0), ("tia", 1)]


def tiny_config(*overrides: str) -> Config:
    return load([*TINY, *overrides])


def copy_configs(target: Path) -> Path:
    """A copy of the checkout's configs/ at ``target``, for a test to add experiments to."""
    shutil.copytree(REPO / "configs", target)
    return target


def write_experiment(configs: Path, name: str, spec: dict) -> str:
    (configs / "experiment" / f"{name}.yaml").write_text(yaml.safe_dump(spec))
    return name


def pipeline(*args: str, env: dict | None = None) -> None:
    """``python -m pipeline ...`` in a subprocess; fails the test with the end of its stderr."""
    done = subprocess.run([sys.executable, "-m", "pipeline", *args], capture_output=True, text=True,
                          env={**os.environ, **(env or {})})
    assert done.returncode == 0, done.stderr[-3000:]


def pytest_collection_modifyitems(items):
    """Tests marked ``longest`` first (a stable sort): with two workers (pytest-xdist, ``--dist
    loadfile --no-loadscope-reorder``) the other one gets through the rest meanwhile."""
    items.sort(key=lambda item: item.get_closest_marker("longest") is None)


@pytest.fixture(autouse=True)
def _seeded():
    torch.manual_seed(0)


@pytest.fixture(scope="session")
def mini_smoke(tmp_path_factory):
    """The miniature Table 4 at the smoke budget (`pipeline run mini_manyworld budget=smoke`, then
    `figures`): its whole structure in minutes, written to ``mini_manyworld+budget-smoke``."""
    root = tmp_path_factory.mktemp("mini_smoke")
    paths = ["--results", str(root / "results"), "--figures", str(root / "paper_figs")]
    pipeline("run", "mini_manyworld", "budget=smoke", *paths)
    pipeline("figures", "mini_manyworld", "--override", "budget=smoke", *paths)
    return root


@pytest.fixture(scope="session")
def mini_learned(tmp_path_factory):
    """The runs of :data:`LEARNED_CELLS` as the miniature trains them (its settings and budget, seed
    0), each evaluated in-domain beside the random policy: an experiment file of a copied configs/
    that keeps only those cells, the first evaluation and the random reference."""
    root = tmp_path_factory.mktemp("mini_learned")
    configs = copy_configs(root / "configs")
    spec = yaml.safe_load((configs / "experiment" / "mini_manyworld.yaml").read_text())
    spec.update(seeds=[0], evaluations=spec["evaluations"][:1], references=["random"],
                cells=[c for c in spec["cells"] if (c["method"], c["env.distractors"]) in LEARNED_CELLS])
    write_experiment(configs, "mini_learned", spec)
    pipeline("run", "mini_learned", "--results", str(root / "results"), "--figures", str(root / "paper_figs"),
             env={"TIA_CONFIG_DIR": str(configs)})
    return root / "results"
