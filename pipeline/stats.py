"""Statistics of the paper's tables and text, and of modern RL reporting.

(The mean and sample std of the tables are ``tia.returns.mean_std``, shared with ``tia.evaluate``.)

* :func:`welch_t_test`: Welch's unequal-variance t-test between two methods (the appendix's t, p),
  and :func:`welch_interval`: the difference of their means with its confidence interval, which
  says how large a difference the seeds exclude where the test finds none;
* :func:`iqm` and :func:`iqm_confidence_interval`: interquartile mean over runs, with a seeded
  stratified bootstrap (runs resampled within each task) percentile interval;
* :func:`expected_range`: how far noise alone moves a flat curve over a number of evaluations
  (Fig. 6's convergence check).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np


def _welch(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    """mean(a) - mean(b), its standard error, and the Welch-Satterthwaite degrees of freedom."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    dof = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    return float(a.mean() - b.mean()), math.sqrt(va + vb), float(dof)


def welch_t_test(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    """(t, two-sided p, Welch-Satterthwaite degrees of freedom) for mean(a) - mean(b)."""
    difference, error, dof = _welch(a, b)
    t = difference / error
    from scipy import stats as scipy_stats  # imported when used: it takes about a second

    p = 2 * scipy_stats.t.sf(abs(t), dof)
    return float(t), float(p), dof


def welch_interval(a: Sequence[float], b: Sequence[float], confidence: float = 0.95) -> tuple[float, float, float]:
    """mean(a) - mean(b) and its two-sided ``confidence`` interval (the interval of Welch's test)."""
    difference, error, dof = _welch(a, b)
    from scipy import stats as scipy_stats

    half = float(scipy_stats.t.ppf(0.5 + confidence / 2, dof)) * error
    return difference, difference - half, difference + half


def iqm(values: Sequence[float]) -> float:
    """Mean of the middle 50 % (scipy's trim_mean with 25 % cut on each side)."""
    from scipy import stats as scipy_stats

    return float(scipy_stats.trim_mean(np.asarray(values, dtype=float), 0.25))


def iqm_confidence_interval(scores: dict[str, Sequence[float]], confidence: float = 0.95, samples: int = 2000,
                            seed: int = 0) -> tuple[float, float, float]:
    """IQM over all runs of all tasks, and its stratified-bootstrap percentile interval.

    ``scores`` maps a task to its runs' scores; each bootstrap sample redraws every task's runs with
    replacement (keeping the number per task), as rliable does.
    """
    rng = np.random.default_rng(seed)
    tasks = [np.asarray(v, dtype=float) for v in scores.values() if len(v)]
    runs = np.concatenate(tasks)
    point = iqm(runs)
    # Indices into ``runs``, drawn sample by sample and task by task (the seeded stream's order), then
    # every sample's IQM in one trim_mean along axis 1: the numbers of a trim_mean of each sample alone,
    # without 2,000 calls of scipy's per-call overhead (about 1 ms each: 2 s and more per table cell).
    offsets = np.cumsum([0] + [len(t) for t in tasks[:-1]])
    index = np.empty((samples, runs.size), dtype=np.int64)  # (samples, runs)
    for i in range(samples):
        index[i] = np.concatenate([offset + rng.integers(0, len(t), len(t)) for t, offset in zip(tasks, offsets)])
    from scipy import stats as scipy_stats

    draws = scipy_stats.trim_mean(runs[index], 0.25, axis=1)  # (samples,)
    alpha = (1 - confidence) / 2
    return point, float(np.quantile(draws, alpha)), float(np.quantile(draws, 1 - alpha))


def expected_range(points: int) -> float:
    """The expected range (max - min) of ``points`` independent standard normal draws: the "d2"
    constant of quality control (1.128 for 2 draws, 1.693 for 3), the integral over x of
    1 - Phi(x)^n - (1 - Phi(x))^n."""
    if points < 2:
        return 0.0
    from scipy import special

    x = np.linspace(-12.0, 12.0, 24001)
    cdf = special.ndtr(x)
    return float(np.trapezoid(1 - cdf**points - (1 - cdf) ** points, x))
