"""numba kernels of disparity post-processing (pure: numpy, numba only)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(nogil=True, cache=True)
def fill_rows(disp, out):
    """Row-wise background fill: each NaN pixel of disp takes the smaller of the nearest non-NaN
    values to its left and right in its row (the one that exists if only one does; NaN if none).

    disp, out: (H, W) float32 px (out may not alias disp)."""
    h, w = disp.shape
    nan = np.float32(np.nan)
    for y in range(h):
        last = nan
        for x in range(w):  # nearest valid value to the left (or the pixel itself)
            v = disp[y, x]
            if v == v:
                last = v
            out[y, x] = last
        last = nan
        for x in range(w - 1, -1, -1):
            v = disp[y, x]
            if v == v:
                last = v
            elif last == last:
                lv = out[y, x]
                out[y, x] = min(lv, last) if lv == lv else last


@njit(nogil=True, cache=True)
def _med3(a, b, c):
    return max(min(a, b), min(max(a, b), c))


@njit(nogil=True, cache=True)
def median5_columns(disp, out):
    """Median of 5 vertically adjacent pixels (rows y − 2 .. y + 2, borders replicate), by
    min/max: med3(e, max(min(a, b), min(c, d)), min(max(a, b), max(c, d))) is the exact median
    of a..e. A NaN neighbour counts as the centre value; a NaN centre stays NaN.

    disp, out: (H, W) float32 px (out may not alias disp)."""
    h, w = disp.shape
    for y in range(h):
        ra = disp[max(y - 2, 0)]
        rb = disp[max(y - 1, 0)]
        rc = disp[y]
        rd = disp[min(y + 1, h - 1)]
        re = disp[min(y + 2, h - 1)]
        o = out[y]
        for x in range(w):
            e = rc[x]
            a = ra[x] if ra[x] == ra[x] else e
            b = rb[x] if rb[x] == rb[x] else e
            c = rd[x] if rd[x] == rd[x] else e
            d = re[x] if re[x] == re[x] else e
            v = _med3(e, max(min(a, b), min(c, d)), min(max(a, b), max(c, d)))
            o[x] = v if e == e else e
