"""End to end: the miniature Table 4 from scratch at the smoke budget (`python -m pipeline run
mini_manyworld budget=smoke`, then `figures`), checked cell by cell: the layout, every cell filled
from its seeds, the references, figures and caption, every number traced back to its run. Whether
the miniature's runs learn at its own budget is tests/test_learning.py's question."""

import json
from pathlib import Path

import pytest

from pipeline import experiments
from tia.rundir import is_done

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def smoke() -> experiments.Experiment:
    return experiments.load("mini_manyworld", ["budget=smoke"])


def load_table(root: Path, smoke: experiments.Experiment) -> dict:
    return json.loads((root / "paper_figs" / smoke.output_name / "table4.json").read_text())


def number(cell: str) -> float:
    return float(cell.split(" ± ")[0])


def test_table4_has_the_paper_layout_and_every_cell_filled(mini_smoke, smoke):
    table = load_table(mini_smoke, smoke)
    assert table["header"] == ["Training condition", "Dreamer, 0", "Dreamer, 1", "Dreamer, 2", "TIA, 1", "TIA, 2"]
    rows = {row[0]: row[1:] for row in table["rows"]}
    assert list(rows)[:2] == ["In-domain", "Transfer"]
    for name in ("In-domain", "Transfer"):
        for cell in rows[name]:
            assert "missing" not in cell and "seeds)" not in cell, cell  # all seeds of every cell
            assert "[paper " in cell  # the paper's value beside ours
    for name in ("Random policy, in-domain", "Random policy, transfer", "Servo policy, in-domain",
                 "Servo policy, transfer"):
        assert all(" ± " in cell for cell in rows[name]), name
    for suffix in ("md", "tex"):
        assert (mini_smoke / "paper_figs" / smoke.output_name / f"table4.{suffix}").is_file()
    for figure in ("fig6", "fig8", "fig5"):
        for suffix in ("png", "pdf"):
            assert (mini_smoke / "paper_figs" / smoke.output_name / f"{figure}.{suffix}").is_file()
    assert "env steps per run" in table["caption"] and "updates per run" in table["caption"]


def test_numbers_lie_between_zero_and_the_servo_policy(mini_smoke, smoke):
    rows = {row[0]: row[1:] for row in load_table(mini_smoke, smoke)["rows"]}
    for evaluation in ("in-domain", "transfer"):
        servo = [number(c) for c in rows[f"Servo policy, {evaluation}"]]
        for cell, best in zip(rows["In-domain" if evaluation == "in-domain" else "Transfer"], servo):
            assert 0 <= number(cell) <= best + 5, (evaluation, cell, best)


def test_every_cell_traces_back_to_its_runs_and_evaluations(mini_smoke, smoke):
    table = load_table(mini_smoke, smoke)
    results = mini_smoke / "results"
    for name, cell in table["cells"].items():
        if not cell.get("runs"):
            continue
        assert len(cell["runs"]) == len(smoke.seeds), name
        for run, evaluation, value in zip(cell["runs"], cell["evaluations"], cell["values"]):
            assert is_done(results / "runs" / run)
            data = json.loads((results / "evals" / f"{evaluation}.json").read_text())
            assert data["run"] == run and data["mean"] == pytest.approx(value)
    sources = json.loads((results / smoke.output_name / "sources.json").read_text())
    assert len(sources["runs"]) == len(smoke.runs) and all(s["config_sha256"] for s in sources["runs"].values())
