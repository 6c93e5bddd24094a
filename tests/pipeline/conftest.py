from pathlib import Path

import pytest

from tests.conftest import copy_configs, write_experiment

#: The tiny experiment's schedule: budget keys go under its budget's entry (experiments.py).
TINY_BUDGET = ["budget.steps=500", "budget.log_every=250", "budget.eval_every=500"]
#: A seconds-long experiment with Table 4's structure.
TINY_EXPERIMENT = {
    "description": "tiny",
    "outputs": ["table4", "fig6", "fig8", "fig5"],
    "budget": "smoke",
    "seeds": [0],
    "overrides": ["model.width=0.25", "agent.eval_samples=4"],
    "budgets": {"smoke": {"overrides": TINY_BUDGET}},
    "cells": [{"method": "dreamer", "env.distractors": 0}, {"method": "tia", "env.distractors": 1}],
    "evaluations": [{"name": "in_domain", "episodes": 1},
                    {"name": "transfer", "episodes": 1, "env": {"distractors": 3}}],
    "references": ["random", "servo"],
}


@pytest.fixture
def configs(tmp_path, monkeypatch):
    """A copy of configs/ (with extra experiments written by the test) that the code reads."""
    target = copy_configs(tmp_path / "configs")
    monkeypatch.setenv("TIA_CONFIG_DIR", str(target))
    return lambda name, spec: write_experiment(target, name, spec)


@pytest.fixture
def store(tmp_path):
    from pipeline.store import Store

    return Store.at(tmp_path / "results", tmp_path / "paper_figs")


def fresh_clone(store, folder: Path, experiment: str = "tiny"):
    """The store a fresh clone of the repository has: the experiment's committed aggregates, no runs."""
    import shutil

    from pipeline.store import Store

    clone = Store.at(folder / "clone", folder / "clone_figs")
    shutil.copytree(store.experiment_dir(experiment), clone.experiment_dir(experiment))
    return clone


def alive(pid: int) -> bool:
    """Running, not a zombie that nobody has reaped yet (a container's init may never reap it)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def local_workers(results: Path) -> list[int]:
    """The pids of the live local workers on jobs of this results folder (their job files are in it)."""
    pids = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            args = cmdline.read_bytes().split(b"\0")
        except OSError:  # ended meanwhile
            continue
        if b"pipeline.worker" in args and any(arg.startswith(str(results).encode()) for arg in args):
            pids.append(int(cmdline.parent.name))
    return [pid for pid in pids if alive(pid)]
