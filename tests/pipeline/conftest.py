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
