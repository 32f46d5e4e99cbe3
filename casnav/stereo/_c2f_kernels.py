"""numba kernel of the coarse-to-fine disparity bounds (pure: numpy, numba only)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(nogil=True, cache=True)
def band_histogram_ranges(disp, y0, y1, q, bin_px, out_lo, out_hi, out_n):
    """Robust disparity range of bands of rows read off histograms: for band b (rows
    y0[b] <= y < y1[b] of disp), out_lo[b] <= the q-th and out_hi[b] >= the (100 - q)-th
    percentile of its finite values (numpy's linear interpolation), each the edge of the
    ``bin_px``-wide bin holding the nearest value on its side; out_n[b] = finite values.

    disp: (H, W) float32 px >= 0, NaN = invalid. y0, y1: (B,) int64. out_lo, out_hi: (B,)
    float64; out_n: (B,) int64 (lo, hi unset where 0).
    """
    h, w = disp.shape
    vmax = 0.0
    for y in range(h):
        for x in range(w):
            v = disp[y, x]
            if v == v and v > vmax:
                vmax = v
    nb = int(vmax / bin_px) + 2
    hist = np.zeros((h, nb), np.int64)
    for y in range(h):
        for x in range(w):
            v = disp[y, x]
            if v == v:
                hist[y, min(int(max(v, 0.0) / bin_px), nb - 1)] += 1
    win = np.empty(nb, np.int64)
    f = q / 100.0
    for b in range(y0.size):
        win[:] = 0
        for y in range(y0[b], y1[b]):
            for k in range(nb):
                win[k] += hist[y, k]
        n = 0
        for k in range(nb):
            n += win[k]
        out_n[b] = n
        if n == 0:
            continue
        rank_lo = np.floor(f * (n - 1))  # the percentiles lie between the values of these ranks
        rank_hi = np.ceil((1.0 - f) * (n - 1))
        c = 0
        klo = -1
        khi = -1
        for k in range(nb):
            c += win[k]
            if klo < 0 and c > rank_lo:
                klo = k
            if khi < 0 and c > rank_hi:
                khi = k
                break
        out_lo[b] = klo * bin_px
        out_hi[b] = (khi + 1) * bin_px
