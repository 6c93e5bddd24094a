import shutil
import subprocess

import pytest

from pipeline.cli import main
from pipeline.renderers import PAPER_ORDER, RENDERERS
from pipeline.renderers.claims import CLAIMS
from pipeline.report import heading
from tests.conftest import REPO


def test_every_output_and_claim_is_in_the_report_with_the_command_that_produces_it(store, capsys):
    assert main(["figures", "--results", str(store.root), "--figures", str(store.figures)]) == 0
    report = (store.figures / "README.md").read_text()
    assert set(PAPER_ORDER) == set(RENDERERS)
    positions = [report.index(f"## {heading(paper_id)}: {RENDERERS[paper_id].title}\n") for paper_id in PAPER_ORDER]
    assert positions == sorted(positions)  # the paper's order
    # Without data: the command and its cost, at the experiment's budget, its cpu miniature and at smoke.
    assert ("- `dmc_transfer`, budget `paper`: `python -m pipeline run dmc_transfer` (75 runs, 75,000,000 env "
            "steps; `budget=cpu`: 30 runs, 600,000 env steps; `budget=smoke`: 15 runs, 45,000 env steps)") in report
    for claim in CLAIMS:
        if claim.output != "text_pixel_share":
            assert f"| {claim.text} | {claim.output} | - | - | no data: run `python -m pipeline run" in report
    # Table 2 and the random-policy pixel shares need no runs.
    assert "λ_Radv" in report
    assert "| text_pixel_share | `configs` | cheetah, 100 random-policy frames | 83 % | 83 % | **holds** |" in report


def tracked(folder: str) -> list[str]:
    done = subprocess.run(["git", "ls-files", folder], cwd=REPO, capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip("not a git checkout")
    return done.stdout.split()


def test_the_committed_report_and_figures_rebuild_unchanged_from_a_fresh_clone(tmp_path, capsys):
    """As on a fresh clone: the committed aggregates only, no raw runs, no render stamps."""
    files = tracked("results") + tracked("paper_figs")
    assert "paper_figs/README.md" in files
    for name in files:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / name, tmp_path / name)
    assert main(["figures", "--results", str(tmp_path / "results"), "--figures", str(tmp_path / "paper_figs")]) == 0
    changed = [name for name in files if (tmp_path / name).read_bytes() != (REPO / name).read_bytes()]
    assert changed == []


def test_an_experiment_whose_stored_results_were_not_drawn_says_why(store):
    from pipeline.experiments import load
    from pipeline.report import Rendered, _section

    experiment = load("mini_manyworld", ["budget=smoke"])
    why = "of learner version 1, and this checkout trains version 2"
    lines = _section("table4", [Rendered(experiment, [], why)], store)
    entry = next(line for line in lines if line.startswith(f"- `{experiment.output_name}`"))
    assert entry.endswith(f"; its stored results are {why}: kept, not shown")
