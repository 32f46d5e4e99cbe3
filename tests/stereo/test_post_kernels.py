"""The post-processing kernels equal slow, obvious pure-Python versions."""

from __future__ import annotations

import numpy as np

from casnav.stereo._post_kernels import fill_rows, median5_columns


def fill_reference(d):
    h, w = d.shape
    out = d.copy()
    for y in range(h):
        for x in range(w):
            if not np.isnan(d[y, x]):
                continue
            left = [d[y, i] for i in range(x - 1, -1, -1) if not np.isnan(d[y, i])]
            right = [d[y, i] for i in range(x + 1, w) if not np.isnan(d[y, i])]
            cands = left[:1] + right[:1]
            out[y, x] = min(cands) if cands else np.nan
    return out


def test_fill_rows_equals_reference(rng):
    d = rng.uniform(0, 30, (9, 23)).astype(np.float32)
    d[rng.random(d.shape) < 0.5] = np.nan
    d[3] = np.nan  # a row with nothing to fill from
    d[4, :10] = np.nan  # a run touching the left border
    d[5, -7:] = np.nan  # and the right border
    out = np.empty_like(d)
    fill_rows(d, out)
    np.testing.assert_array_equal(out, fill_reference(d))
    assert np.isnan(out[3]).all() and not np.isnan(out[4:6]).any()


def median5_reference(d):
    """Sorted middle of the 5 vertical neighbours (borders replicate; a NaN neighbour counts as
    the centre; a NaN centre stays NaN)."""
    h, w = d.shape
    out = np.empty_like(d)
    for y in range(h):
        for x in range(w):
            c = d[y, x]
            vals = [d[min(max(y + k, 0), h - 1), x] for k in range(-2, 3)]
            vals = [c if np.isnan(v) else v for v in vals]
            out[y, x] = c if np.isnan(c) else sorted(vals)[2]
    return out


def test_median5_columns_equals_reference(rng):
    d = rng.integers(0, 6, (12, 9)).astype(np.float32)  # many ties
    d[rng.random(d.shape) < 0.2] = np.nan
    out = np.empty_like(d)
    median5_columns(d, out)
    np.testing.assert_array_equal(out, median5_reference(d))
