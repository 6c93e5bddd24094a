"""How returns are summarised, in one place: their mean and sample standard deviation.

``tia.evaluate`` reports the episodes of an evaluation with it, and every table of the pipeline
summarises episodes (reference policies) and seeds (trained runs) with it.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Mean and sample std (ddof = 1; 0 for a single value, NaN for none)."""
    array = np.asarray(values, dtype=float)
    if array.size == 0:
        return math.nan, math.nan
    return float(array.mean()), float(array.std(ddof=1)) if array.size > 1 else 0.0
