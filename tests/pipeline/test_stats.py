import math

import numpy as np
import pytest

from pipeline.stats import expected_range, iqm, iqm_confidence_interval, welch_interval, welch_t_test
from tia.returns import mean_std


def test_mean_and_sample_std():
    mean, std = mean_std([1.0, 2.0, 3.0, 6.0])
    assert mean == 3.0
    assert std == pytest.approx(math.sqrt((4 + 1 + 0 + 9) / 3))
    assert mean_std([5.0]) == (5.0, 0.0)
    assert all(math.isnan(x) for x in mean_std([]))


def test_welch_t_test_by_hand():
    a, b = [10.0, 12.0, 14.0], [1.0, 2.0, 3.0, 4.0]
    # means 12 and 2.5; variances 4 and 5/3; standard error^2 = 4/3 + 5/12 = 1.75
    t, p, dof = welch_t_test(a, b)
    assert t == pytest.approx(9.5 / math.sqrt(1.75))
    assert dof == pytest.approx(1.75**2 / ((4 / 3) ** 2 / 2 + (5 / 12) ** 2 / 3))
    from scipy import stats

    assert p == pytest.approx(stats.ttest_ind(a, b, equal_var=False).pvalue)
    assert 0 < p < 0.01


def test_welch_interval_by_hand():
    # means 2 and 5, variances 1 and 1: standard error sqrt(2/3), 4 degrees of freedom (t 2.7764 at 97.5 %)
    difference, low, high = welch_interval([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    assert difference == -3.0
    assert (low, high) == pytest.approx((-3 - 2.776445 * math.sqrt(2 / 3), -3 + 2.776445 * math.sqrt(2 / 3)))
    _, low90, high90 = welch_interval([1.0, 2.0, 3.0], [4.0, 5.0, 6.0], confidence=0.9)
    assert low < low90 < high90 < high


def test_interquartile_mean_by_hand():
    # 8 values: the middle 50 % are 3, 4, 5, 6
    assert iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(4.5)


def test_stratified_bootstrap_interval_is_seeded_and_brackets_the_point():
    scores = {"a": [1.0, 2.0, 3.0, 4.0, 5.0], "b": [10.0, 11.0, 12.0, 13.0]}
    first = iqm_confidence_interval(scores, seed=3, samples=500)
    assert first == iqm_confidence_interval(scores, seed=3, samples=500)
    point, low, high = first
    assert point == pytest.approx(iqm(np.concatenate([scores["a"], scores["b"]])))
    assert low <= point <= high and low < high
    # A task with identical runs contributes no spread.
    assert iqm_confidence_interval({"c": [2.0, 2.0, 2.0]}, samples=50)[1:] == (2.0, 2.0)


def test_the_bootstrap_interval_is_the_percentiles_of_each_resample_s_own_iqm():
    scores = {"a": [1.0, 7.5, 3.25, 4.0, 5.125, 9.0], "b": [10.0, 11.5, 12.75, 20.0], "c": [0.5]}
    rng = np.random.default_rng(4)
    resamples = [iqm(np.concatenate([np.asarray(v)[rng.integers(0, len(v), len(v))] for v in scores.values()]))
                 for _ in range(300)]
    for confidence in (0.95, 0.5):
        _, low, high = iqm_confidence_interval(scores, confidence, samples=300, seed=4)
        alpha = (1 - confidence) / 2
        assert (low, high) == (np.quantile(resamples, alpha), np.quantile(resamples, 1 - alpha))


def test_the_expected_range_of_normal_draws():
    # Two draws: E|X - Y| for X - Y ~ N(0, 2) is 2 / sqrt(pi); three and more: the tabled d2 constants.
    assert expected_range(2) == pytest.approx(2 / math.sqrt(math.pi), abs=1e-6)
    assert [round(expected_range(n), 3) for n in (3, 4, 5, 10)] == [1.693, 2.059, 2.326, 3.078]
    assert expected_range(1) == 0.0
    draws = np.random.default_rng(0).standard_normal((200_000, 3))
    assert np.ptp(draws, axis=1).mean() == pytest.approx(expected_range(3), rel=0.01)
