import json

import pandas as pd

from pipeline.aggregate import COLUMNS
from pipeline.experiments import Evaluation, Experiment
from pipeline.renderers import Context
from pipeline.renderers.tables import text_ttest
from pipeline.stats import welch_t_test


def final_returns(cells: dict[tuple[str, str], list[float]]) -> pd.DataFrame:
    rows = [{"method": method, "env": "dmc", "task": "cheetah_run", "background": background, "seed": seed,
             "source": "eval", "eval": "in_domain", "metric": "return", "value": value}
            for (method, background), values in cells.items() for seed, value in enumerate(values)]
    return pd.DataFrame(rows).reindex(columns=COLUMNS)


def test_t_test_compares_tia_with_dreamer_trained_on_the_same_background(store):
    tia, dreamer_video, dreamer_clean = [600.0, 610.0, 590.0], [300.0, 320.0, 310.0], [900.0, 910.0, 905.0]
    frame = final_returns({("tia", "video"): tia, ("dreamer", "video"): dreamer_video,
                           ("dreamer", "none"): dreamer_clean, ("tia", "noise"): [500.0], ("dreamer", "noise"): [400.0]})
    experiment = Experiment("t", "", ["text_ttest"], "paper", [0, 1, 2], [], [Evaluation("in_domain", 10, {})], [],
                            0, {})
    text_ttest(Context(experiment, frame, store, {}))
    table = json.loads((store.figure_dir("t") / "text_ttest.json").read_text())
    assert table["header"][:2] == ["task", "background"]
    assert len(table["rows"]) == 2  # no TIA without background: nothing to test there
    row, noise = table["rows"]
    assert noise == ["cheetah_run", "noise", "-", "-", "-", "1/1", "-"]  # too few seeds for a statistic
    t, p, _ = welch_t_test(tia, dreamer_video)
    assert row[:4] == ["cheetah_run", "video", f"{t:.2f}", f"{p:.3f}"]
    assert row[-2:] == ["3/3", "t=2.21, p=0.061"]  # the paper's value, for video backgrounds
    assert table["cells"]["cheetah_run, video"] == {"tia": tia, "dreamer": dreamer_video}
