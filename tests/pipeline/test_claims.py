"""Each claim checked on hand-made aggregates: where it holds, where it does not, with too few runs."""

import pandas as pd
import pytest

from pipeline.aggregate import COLUMNS
from pipeline.experiments import Evaluation, Experiment, Run
from pipeline.renderers import Context
from pipeline.renderers.claims import CLAIMS, FAILS, HOLDS, NO_DATA

EVALUATIONS = [Evaluation("in_domain", 10, {}), Evaluation("transfer", 10, {})]


def check(store, output: str, rows: list[dict]) -> list:
    """The findings of the claim on ``output`` for a long table of ``rows`` (one per run and evaluation)."""
    frame = pd.DataFrame([{"source": "eval", "metric": "return", "eval": "in_domain", **row} for row in rows])
    frame = frame.reindex(columns=COLUMNS)
    runs = [Run(row["run"], 0, None, row["run"], {k: row.get(k) for k in ("method", "task", "distractors")})
            for row in rows]
    experiment = Experiment("claims", "", [output], "paper", [0], runs, EVALUATIONS, [], 0, {})
    (claim,) = [c for c in CLAIMS if c.output == output]
    return claim.check(Context(experiment, frame, store, {}))


def finals(method: str, values: list[float], **labels) -> list[dict]:
    return [{"method": method, "value": v, "run": f"{method}-{labels}-{i}", "seed": i, **labels}
            for i, v in enumerate(values)]


CLEAR, BELOW, ONE = [300.0, 310.0, 305.0], [200.0, 210.0, 190.0], [300.0]


@pytest.mark.parametrize("tia, dreamer, verdict", [(CLEAR, BELOW, HOLDS), (BELOW, CLEAR, FAILS),
                                                   ([250.0, 150.0], [205.0, 195.0], FAILS), (ONE, BELOW, NO_DATA)])
def test_table4_tia_with_two_distractors_beats_dreamer_in_domain_and_on_transfer(store, tia, dreamer, verdict):
    rows = []
    for name in ("in_domain", "transfer"):
        rows += finals("tia", tia, distractors=2, eval=name) + finals("dreamer", dreamer, distractors=2, eval=name)
    rows += finals("tia", BELOW, distractors=1) + finals("dreamer", CLEAR, distractors=1)  # another column: ignored
    findings = check(store, "table4", rows)
    assert [(f.scope, f.verdict) for f in findings] == [("in_domain", verdict), ("transfer", verdict)]
    assert findings[0].paper == "245.8 ± 1.8 vs 217.4 ± 29.3"  # from results/paper_reference.yaml
    if verdict != NO_DATA:
        assert "t=" in findings[0].ours and "p=" in findings[0].ours


@pytest.mark.parametrize("output, higher, lower, evaluation", [
    ("fig10", {"method": "dreamer", "background": "none"}, {"method": "dreamer", "background": "video"}, "in_domain"),
    ("fig11", {"method": "tia", "background": "video"}, {"method": "dreamer", "background": "video"}, "in_domain"),
    ("table3", {"method": "tia", "background": "video"}, {"method": "dreamer", "background": "video"}, "transfer"),
])
def test_per_task_comparisons_give_one_verdict_per_task(store, output, higher, lower, evaluation):
    rows = (finals(higher["method"], CLEAR, task="cheetah_run", background=higher["background"], eval=evaluation)
            + finals(lower["method"], BELOW, task="cheetah_run", background=lower["background"], eval=evaluation)
            + finals(higher["method"], BELOW, task="walker_run", background=higher["background"], eval=evaluation)
            + finals(lower["method"], CLEAR, task="walker_run", background=lower["background"], eval=evaluation)
            + finals(higher["method"], ONE, task="hopper_stand", background=higher["background"], eval=evaluation)
            + finals(lower["method"], BELOW, task="hopper_stand", background=lower["background"], eval=evaluation))
    verdicts = {f.scope: f.verdict for f in check(store, output, rows)}
    assert verdicts == {"cheetah_run": HOLDS, "walker_run": FAILS, "hopper_stand": NO_DATA}


def test_fig11_shows_the_papers_t_test_beside_ours(store):
    rows = (finals("tia", CLEAR, task="hopper_stand", background="video")
            + finals("dreamer", BELOW, task="hopper_stand", background="video"))
    (finding,) = check(store, "fig11", rows)
    assert finding.paper == "t=3.17, p=0.014"


def capacity(video: list[float], clean: list[float], runs: int = 2) -> list[dict]:
    """Dreamer's final returns at widths 0.5, 1, 2 (``runs`` each) under video and without background."""
    rows = []
    for background, means in (("video", video), ("none", clean)):
        for width, mean in zip((0.5, 1.0, 2.0), means):
            rows += [{"method": "dreamer", "task": "cheetah_run", "background": background, "width": width,
                      "value": mean + 5.0 * (i % 2), "run": f"{background}-{width}-{i}"} for i in range(runs)]
    return rows


@pytest.mark.parametrize("video, clean, runs, verdicts", [
    ([200.0, 300.0, 400.0], [800.0, 805.0, 798.0], 2, [HOLDS, HOLDS]),
    ([300.0, 290.0, 310.0], [800.0, 805.0, 798.0], 2, [FAILS, HOLDS]),
    ([200.0, 300.0, 400.0], [600.0, 700.0, 800.0], 2, [HOLDS, FAILS]),
    ([200.0, 300.0, 400.0], [800.0, 805.0, 798.0], 1, [NO_DATA, NO_DATA]),
])
def test_fig1_return_grows_with_width_under_video_and_not_without(store, video, clean, runs, verdicts):
    findings = check(store, "fig1", capacity(video, clean, runs))
    assert [f.verdict for f in findings] == verdicts
    assert findings[0].scope.startswith("background video")


def reward_curves(task: float, adversary: float, mean: float, runs: int = 2) -> list[dict]:
    """TIA's three reward NLLs: high early, then these values over the last fifth of training."""
    rows = []
    for i in range(runs):
        for step in range(1000, 11000, 1000):
            late = step > 8000
            for metric, value in (("reward_loss", task), ("adversary_reward_loss", adversary),
                                  ("mean_predictor_loss", mean)):
                rows.append({"source": "train", "method": "tia", "distractors": 2, "run": f"tia-{i}", "step": step,
                             "metric": metric, "value": value if late else 2.0})
    return rows


@pytest.mark.parametrize("task, adversary, runs, verdict", [
    (0.93, 0.97, 2, HOLDS),  # the adversary gains 0.01 of the task head's 0.05
    (0.93, 0.94, 2, FAILS),  # the adversary predicts the reward nearly as well as the task head
    (0.99, 1.00, 2, FAILS),  # the task head no better than the mean predictor
    (0.93, 0.97, 1, NO_DATA),
])
def test_fig8_adversary_stays_at_the_mean_predictor_while_the_task_head_falls(store, task, adversary, runs, verdict):
    frame = pd.DataFrame(reward_curves(task, adversary, 0.98, runs)).reindex(columns=COLUMNS)
    experiment = Experiment("claims", "", ["fig8"], "paper", [0], [], EVALUATIONS, [], 0, {})
    (claim,) = [c for c in CLAIMS if c.output == "fig8"]
    (finding,) = claim.check(Context(experiment, frame, store, {}))
    assert (finding.scope, finding.verdict) == ("ManyWorld, 2 distractors", verdict)


def test_pixel_shares_are_checked_per_domain_against_the_papers(store):
    share = {"source": "eval", "metric": "background_share", "eval": "in_domain"}
    rows = [{**share, "method": "dreamer", "task": "walker_walk", "value": 0.60, "run": "a"},
            {**share, "method": "dreamer", "task": "walker_run", "value": 0.64, "run": "b"},
            {**share, "method": "tia", "task": "hopper_stand", "value": 0.50, "run": "c"}]
    findings = {f.scope: (f.ours, f.paper, f.verdict) for f in check(store, "text_pixel_share", rows)}
    assert findings == {"walker, Dreamer evaluations": ("62 % (mean of 2 evaluations)", "63 %", HOLDS),
                        "hopper, TIA evaluations": ("50 % (mean of 1 evaluation)", "77 %", FAILS),
                        "cheetah": ("no evaluation with a background on this domain", "83 %", NO_DATA)}
