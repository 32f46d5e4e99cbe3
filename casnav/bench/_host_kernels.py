"""numba kernel of the host yardstick (pure: numpy, numba only)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(nogil=True, cache=True)
def spin(n_steps):
    """A fixed amount of pure arithmetic (no memory traffic, GIL released): ``n_steps`` steps of a
    serial dependency chain (a 32-bit linear congruential generator), so the time is
    proportional to ``n_steps`` and cannot be vectorised away. Returns the final state (int64)."""
    s = np.int64(12345)
    for _ in range(n_steps):
        s = (s * np.int64(1664525) + np.int64(1013904223)) & np.int64(0xFFFFFFFF)
    return s
