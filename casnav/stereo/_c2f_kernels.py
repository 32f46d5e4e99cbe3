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


@njit(nogil=True, cache=True)
def block_bounds(disp, h, lanes, row_margin, row_scale, q, bin_px, margin, nd, group, lo, hi):
    """Disparities [lo[b], hi[b]) each row block of ``lanes`` rows of an h-row image searches,
    from the coarse disparity map ``disp`` (full-size px, NaN = invalid; a coarse row covers
    ``row_scale`` image rows): the block's coarse rows, ``row_margin`` image rows more above and
    below, give the q-th and (100 − q)-th percentiles (``band_histogram_ranges``), widened by
    ``margin`` px and clipped to 0..nd (at least one disparity); a block with no valid coarse
    value searches 0..nd. Then each aligned group of ``group`` blocks takes the union of its
    blocks' ranges (the kernel computes a group's costs over one range).

    disp: (Hc, Wc) float32. lo, hi: (n_blocks,) int64 out, n_blocks = ceil(h / lanes).
    (One call for what took some twenty numpy calls on small arrays: 0.19 ms per frame at
    320 px, on the critical path of both threads.)"""
    n = lo.size
    sy = 1.0 / row_scale
    y0 = np.empty(n, np.int64)
    y1 = np.empty(n, np.int64)
    for b in range(n):
        y0[b] = np.int64(np.floor(max(b * lanes - row_margin, 0) * sy))
        y1[b] = max(np.int64(np.ceil(min((b + 1) * lanes + row_margin, h) * sy)), y0[b] + 1)
    vlo = np.zeros(n)
    vhi = np.zeros(n)
    count = np.zeros(n, np.int64)
    band_histogram_ranges(disp, y0, y1, q, bin_px, vlo, vhi, count)
    for b in range(n):
        if count[b] > 0:
            lo[b] = min(max(np.int64(np.floor(vlo[b])) - margin, 0), nd - 1)
            hi[b] = max(min(np.int64(np.ceil(vhi[b])) + margin + 1, nd), lo[b] + 1)
        else:
            lo[b] = 0
            hi[b] = nd
    for g0 in range(0, n, group):
        g1 = min(g0 + group, n)
        a = lo[g0]
        z = hi[g0]
        for b in range(g0 + 1, g1):
            a = min(a, lo[b])
            z = max(z, hi[b])
        for b in range(g0, g1):
            lo[b] = a
            hi[b] = z
