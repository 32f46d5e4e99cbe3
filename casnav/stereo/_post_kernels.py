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
    for y in range(h):  # (selects, not branches: NaN patterns are unpredictable)
        row = disp[y]
        o = out[y]
        last = nan
        for x in range(w):  # nearest valid value to the left (or the pixel itself)
            v = row[x]
            last = v if v == v else last
            o[x] = last
        last = nan
        for x in range(w - 1, -1, -1):  # and to the right: the smaller of the two
            v = row[x]
            lv = o[x]
            both = min(lv, last) if lv == lv else last
            o[x] = v if v == v else (both if last == last else lv)
            last = v if v == v else last


@njit(nogil=True, cache=True)
def _med3(a, b, c):
    return max(min(a, b), min(max(a, b), c))


@njit(nogil=True, cache=True)
def post_rows(disp, flags, margin, y0, y1, need, median, inv_units, conf_margin, disp_out, conf_out):
    """Rows y0..y1-1 of the post-processed map: the vertical median of ``median`` (odd; 1 =
    none) disparities around each pixel over all rows of ``disp`` (borders replicate; a NaN
    neighbour counts as the centre value; a NaN centre stays NaN), NaN where
    ``flags & need != need`` (need: the required FLAG_* bits), and the confidence
    clip(margin · inv_units / conf_margin, 0, 1) (float32 steps in that order), 0 where invalid.

    disp, margin: (H, W) float32 (disparity px, kernel cost units), flags: (H, W) uint8.
    disp_out, conf_out: (y1 - y0, W) float32 out, disparity px and confidence."""
    h, w = disp.shape
    r = max(median, 1) // 2
    nan = np.float32(np.nan)
    one = np.float32(1.0)
    zero = np.float32(0.0)
    buf = np.empty(2 * r + 1, np.float32)
    for y in range(y0, y1):
        rc = disp[y]
        fl = flags[y]
        mg = margin[y]
        o = disp_out[y - y0]
        oc = conf_out[y - y0]
        if r == 2:  # the default, by min/max: med3(e, max(min(a, b), min(c, d)), min(max(a, b), max(c, d)))
            # is the exact median of a..e
            ra = disp[max(y - 2, 0)]
            rb = disp[max(y - 1, 0)]
            rd = disp[min(y + 1, h - 1)]
            re = disp[min(y + 2, h - 1)]
            for x in range(w):
                e = rc[x]
                a = ra[x] if ra[x] == ra[x] else e
                b = rb[x] if rb[x] == rb[x] else e
                c = rd[x] if rd[x] == rd[x] else e
                d = re[x] if re[x] == re[x] else e
                v = _med3(e, max(min(a, b), min(c, d)), min(max(a, b), max(c, d)))
                o[x] = v if e == e else e
        elif r > 0:  # any other size: insertion sort of each window
            for x in range(w):
                e = rc[x]
                for k in range(2 * r + 1):
                    u = disp[min(max(y - r + k, 0), h - 1), x]
                    u = u if u == u else e
                    j = k
                    while j > 0 and buf[j - 1] > u:
                        buf[j] = buf[j - 1]
                        j -= 1
                    buf[j] = u
                o[x] = buf[r] if e == e else e
        else:
            for x in range(w):
                o[x] = rc[x]
        for x in range(w):
            ok = (fl[x] & need) == need
            o[x] = o[x] if ok else nan
            oc[x] = min(max((mg[x] * inv_units) / conf_margin, zero), one) if ok else zero
