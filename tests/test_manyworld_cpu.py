"""The committed results of `manyworld_cpu` (Table 4 with Dreamer-Inverse, Figs. 6, 8, 5 from 5
seeds per cell) and `manyworld_cpu_failures` (Fig. 12's ManyWorld panel): every cell holds its
5 seeds, the table its statistics, and every number traces back to one run of the experiments as
they are configured now. Reads the checkout's results/ and paper_figs/; trains nothing."""

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from pipeline import experiments

REPO = Path(__file__).resolve().parents[1]
RESULTS, FIGURES = REPO / "results", REPO / "paper_figs"
COLUMNS = ["Dreamer, 0", "Dreamer, 1", "Dreamer, 2", "TIA, 1", "TIA, 2", "Dreamer-Inverse, 1", "Dreamer-Inverse, 2"]


def table4() -> dict:
    return json.loads((FIGURES / "manyworld_cpu" / "table4.json").read_text())


def sources(name: str) -> dict:
    return json.loads((RESULTS / name / "sources.json").read_text())


def test_every_cell_has_five_seeds_and_the_table_its_statistics():
    table = table4()
    assert table["header"] == ["Training condition", *COLUMNS]
    rows = {row[0]: row[1:] for row in table["rows"]}
    for evaluation in ("In-domain", "Transfer"):
        for column, cell in zip(COLUMNS, rows[evaluation]):
            assert "missing" not in cell and "seeds)" not in cell, (evaluation, column, cell)
            assert len(table["cells"][f"{evaluation} / {column}"]["values"]) == 5
        assert all("[" in cell and "]" in cell for cell in rows[f"IQM [95 % bootstrap CI], {evaluation.lower()}"])
        welch = dict(zip(COLUMNS, rows[f"Welch's t-test, TIA vs Dreamer, {evaluation.lower()}"]))
        for column, cell in welch.items():
            assert (cell.startswith("t = ") and ", p = " in cell) if column.startswith("TIA") else cell == "-"


def test_the_numbers_trace_back_to_one_run_of_the_configured_experiment():
    experiment = experiments.load("manyworld_cpu")
    runs = sources("manyworld_cpu")["runs"]
    assert set(runs) == {run.key for run in experiment.runs} and len(runs) == 35
    # One run of the pipeline per method at one commit, which the caption names (after TIA's learner
    # version moved, `run --only-missing` trained TIA's runs again and kept the others').
    method = {run.key: run.config.method.name for run in experiment.runs}
    commits: dict[str, set[str]] = {}
    for key, run in runs.items():
        commits.setdefault(method[key], set()).add(run["git_commit"][:7])
    assert all(len(commit) == 1 for commit in commits.values()), commits
    assert all(commit in table4()["caption"] for commit in set.union(*commits.values()))
    assert {run["env_steps"] for run in runs.values()} == {run.config.budget.steps for run in experiment.runs}
    frame = pd.read_csv(RESULTS / "manyworld_cpu" / "long.csv")
    finals = frame[(frame["source"] == "eval") & (frame["metric"] == "return")]
    final = {(row.run, row.eval): row.value for row in finals.itertuples()}
    names = {"In-domain": "in_domain", "Transfer": "transfer"}
    for name, cell in table4()["cells"].items():
        evaluation = names.get(name.split(" / ")[0])
        if evaluation is None or not cell.get("runs"):
            continue
        assert set(cell["runs"]) <= set(runs), name
        assert cell["values"] == pytest.approx([final[(run, evaluation)] for run in cell["runs"]]), name


def test_fig6_shows_how_far_every_curve_moves_over_the_last_fifth_how_far_noise_alone_would_and_the_seeds_needed():
    provenance = json.loads((FIGURES / "manyworld_cpu" / "fig6.json").read_text())
    moves = provenance["last_fifth_move"]
    assert {panel: sorted(curves) for panel, curves in moves.items()} == {
        "0": ["Dreamer"], "1": ["Dreamer", "Dreamer-Inverse", "TIA (λRadv 600)"],
        "2": ["Dreamer", "Dreamer-Inverse", "TIA (λRadv 150)"]}
    assert all(math.isfinite(move) for curves in moves.values() for move in curves.values())
    noise = provenance["evaluation_noise"]
    assert {panel: sorted(curves) for panel, curves in noise.items()} == {
        panel: sorted(curves) for panel, curves in moves.items()}
    assert all(0 < value < 1 for curves in noise.values() for value in curves.values())  # every run kept its spread
    seeds = provenance["seeds_for_converged_move"]
    assert {panel: sorted(curves) for panel, curves in seeds.items()} == {
        panel: sorted(curves) for panel, curves in moves.items()}
    assert all(isinstance(n, int) and n >= 1 for curves in seeds.values() for n in curves.values())


def test_fig12_shows_tia_with_table_2s_lambdas_and_both_failure_types():
    provenance = json.loads((FIGURES / "manyworld_cpu_failures" / "fig12.json").read_text())
    settings = {name.split(": ")[0] for name in provenance}
    assert settings == {"TIA λ_Radv=150, λ_Os=2", "TIA λ_Radv=150, λ_Os=20", "TIA λ_Radv=1.5, λ_Os=2"}
    shared = {entry["run"] for name, entry in provenance.items() if name.startswith("TIA λ_Radv=150, λ_Os=2:")}
    assert shared <= set(sources("manyworld_cpu")["runs"])  # the success is manyworld_cpu's run of seed 0
    failures = experiments.load("manyworld_cpu_failures")
    assert set(sources("manyworld_cpu_failures")["runs"]) == {run.key for run in failures.runs}
