"""End to end, through the command line: `paper_dmc` on a reduced grid (one task, one seed,
300-env-step runs) reaches every DMC output of the paper and the reproduction report; `paper_atari`
at its smoke budget renders Figs. 7 and 4."""

import json

import pytest
import yaml

from pipeline import experiments
from pipeline.cli import main
from tests.conftest import REPO

pytestmark = pytest.mark.slow

#: Every run a few seconds long: 100-step episodes, one update phase, one evaluation at the end.
TINY_DMC = ["env.time_limit=100", "budget.steps=300", "budget.eval_every=300", "budget.log_every=100",
            "budget.checkpoint_every=300", "agent.eval_samples=4", "agent.imagine_starts=16"]


def reduced(name: str) -> dict:
    """A DMC experiment of the checkout at the smoke budget, on Cheetah Run only, with tiny runs."""
    spec = yaml.safe_load((REPO / "configs" / "experiment" / f"{name}.yaml").read_text())
    spec.update(budget="smoke", seeds=[0], budgets={"smoke": {"overrides": TINY_DMC}})
    for key in ("env.task", "env.num_videos"):
        if key in spec.get("grid", {}):
            spec["grid"][key] = ["cheetah_run"] if key == "env.task" else [4, 16]  # Fig. 9a: 16
    for evaluation in spec.get("evaluations", []):
        evaluation["episodes"] = 1
    return spec


def test_paper_dmc_reaches_every_dmc_output_and_the_report(configs, store, capsys):
    paper = yaml.safe_load((REPO / "configs" / "experiment" / "paper_dmc.yaml").read_text())
    for name in paper["include"]:
        configs(name, reduced(name))
    folders = ["--results", str(store.root), "--figures", str(store.figures)]
    assert main(["run", "paper_dmc", "--jobs", "2", *folders]) == 0
    assert main(["figures", *folders]) == 0
    capsys.readouterr()
    for part in experiments.load("paper_dmc").parts:
        for output in part.outputs:
            suffix = "md" if output.startswith(("table", "text")) else "png"
            assert (store.figure_dir(part.name) / f"{output}.{suffix}").is_file(), (part.name, output)
    report = (store.figures / "README.md").read_text()
    assert "![Fig. 12, dmc_failures](dmc_failures/fig12.png)" in report
    assert "| text_pixel_share | `dmc_transfer` | cheetah, Dreamer evaluations |" in report
    assert "| fig10 | `dmc_all_domains` | cheetah_run |" in report  # one seed a side: not enough data


def test_paper_atari_at_the_smoke_budget_renders_figs_7_and_4(store, capsys):
    folders = ["--results", str(store.root), "--figures", str(store.figures)]
    assert main(["run", "paper_atari", "budget=smoke", "--jobs", "2", *folders]) == 0
    assert main(["figures", "paper_atari", "--override", "budget=smoke", *folders]) == 0
    capsys.readouterr()
    for part, output in (("atari+budget-smoke", "fig7"), ("atari_rendering+budget-smoke", "fig4")):
        assert (store.figure_dir(part) / f"{output}.png").is_file(), (part, output)
    runs = json.loads((store.figure_dir("atari+budget-smoke") / "fig7.json").read_text())["runs"]
    assert {cell: len(keys) for cell, keys in runs.items()} == {
        f"{game}/{method}": 1 for game in ("demon_attack", "robotank", "yars_revenge")
        for method in ("dreamerv2", "tia_v2")}
