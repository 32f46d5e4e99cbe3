"""Small-sample statistics of the objects stage, without numpy's per-call overhead (the stage
takes a few dozen medians of a handful of values per frame)."""

from __future__ import annotations

import numpy as np


def median(x: np.ndarray) -> float:
    """Median of a non-empty 1-D array of finite values, equal to ``np.median`` (the mean of the
    two middle values for an even count, in the array's dtype)."""
    a = np.asarray(x).reshape(-1)
    n = a.size
    h = n // 2
    part = np.partition(a, h)
    if n % 2:
        return float(part[h])
    return float((part[:h].max() + part[h]) / 2)  # numpy scalars: the sum rounds in a's dtype
