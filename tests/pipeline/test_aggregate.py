"""The long table's summary: final returns per cell and evaluation, over seeds."""

import pandas as pd
import pytest

from tia.returns import mean_std

from pipeline.aggregate import COLUMNS, final_returns, summary
from pipeline.stats import iqm


def long_table(rows: list[dict]) -> pd.DataFrame:
    return pd.DataFrame(rows).reindex(columns=COLUMNS)


def test_the_summary_takes_each_runs_final_evaluation_return_over_seeds():
    rows = [{"cell": "tia", "method": "tia", "seed": seed, "source": "eval", "eval": "in_domain", "step": 100,
             "metric": "return", "value": value} for seed, value in enumerate([10.0, 20.0, 30.0, 60.0])]
    rows += [{"cell": "tia", "method": "tia", "seed": 0, "source": "eval", "eval": "in_domain", "step": 100,
              "metric": "return_std", "value": 5.0},  # a std over episodes is not a return
             {"cell": "tia", "method": "tia", "seed": 0, "source": "train", "eval": None, "step": 50,
              "metric": "return", "value": 999.0},  # an in-training evaluation is not the final one
             {"cell": "tia", "method": "tia", "seed": 0, "source": "eval", "eval": "transfer", "step": 100,
              "metric": "return", "value": 7.0}]
    frame = long_table(rows)
    assert sorted(final_returns(frame)["value"]) == [7.0, 10.0, 20.0, 30.0, 60.0]
    table = summary(frame, seeds=5).set_index("eval")
    in_domain, transfer = table.loc["in_domain"], table.loc["transfer"]
    mean, std = mean_std([10.0, 20.0, 30.0, 60.0])
    assert (in_domain["n"], in_domain["N"]) == (4, 5)  # one seed is missing
    assert in_domain["mean"] == pytest.approx(mean) and in_domain["std"] == pytest.approx(std)
    assert in_domain["iqm"] == pytest.approx(iqm([10.0, 20.0, 30.0, 60.0]))
    assert in_domain["iqm_ci_low"] <= in_domain["iqm"] <= in_domain["iqm_ci_high"]
    assert transfer["n"] == 1 and transfer["mean"] == 7.0
