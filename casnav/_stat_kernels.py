"""numba kernels of small-sample statistics shared by the stages' kernels: the median as
``np.median`` gives it. Pure: imports only numpy and numba."""

import numpy as np
from numba import njit


@njit(nogil=True, cache=True)
def median_sorted(v):
    """Median of an ascending (N,) float64 array, as ``np.median`` gives it (even N: the mean of
    the two middle values, (a + b) / 2); NaN if N = 0."""
    n = v.size
    if n == 0:
        return np.nan
    if n % 2:
        return v[n // 2]
    return (v[n // 2 - 1] + v[n // 2]) / 2.0


@njit(nogil=True, cache=True)
def median(values):
    """Median of (N,) float64 values, none NaN, as ``np.median`` gives it; NaN if N = 0."""
    return median_sorted(np.sort(values))
