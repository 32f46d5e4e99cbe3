"""The post-processing kernels equal slow, obvious pure-Python versions."""

from __future__ import annotations

import numpy as np
import pytest

from casnav.stereo._post_kernels import fill_rows, post_rows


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


def post_reference(d, flags, margin, need, size, inv_units, conf_margin):
    """Sorted middle of the ``size`` vertical neighbours (borders replicate; a NaN neighbour
    counts as the centre; a NaN centre stays NaN), NaN where the flags lack ``need``; the
    confidence clipped to [0, 1], 0 where invalid."""
    h, w = d.shape
    r = max(size, 1) // 2
    out = np.empty_like(d)
    conf = np.empty_like(d)
    for y in range(h):
        for x in range(w):
            c = d[y, x]
            vals = [d[min(max(y + k, 0), h - 1), x] for k in range(-r, r + 1)]
            vals = [c if np.isnan(v) else v for v in vals]
            ok = (int(flags[y, x]) & need) == need
            out[y, x] = (c if np.isnan(c) else sorted(vals)[r]) if ok else np.nan
            conf[y, x] = min(max(np.float32(margin[y, x] * inv_units) / conf_margin, 0), 1) if ok else 0
    return out, conf


@pytest.mark.parametrize("size", [1, 3, 5, 7])
@pytest.mark.parametrize("need", [0, 1, 3])
def test_post_rows_equals_reference(rng, size, need):
    d = rng.integers(0, 6, (12, 9)).astype(np.float32)  # many ties
    d[rng.random(d.shape) < 0.2] = np.nan
    flags = rng.integers(0, 4, d.shape).astype(np.uint8)
    margin = rng.uniform(-5, 60, d.shape).astype(np.float32)
    inv_units, conf_margin = np.float32(1 / 18), np.float32(2)
    want_d, want_c = post_reference(d, flags, margin, need, size, inv_units, conf_margin)
    for y0, y1 in ((0, 12), (0, 5), (5, 12), (3, 4)):  # bands see the whole map's rows
        out, conf = np.empty((y1 - y0, 9), np.float32), np.empty((y1 - y0, 9), np.float32)
        post_rows(d, flags, margin, y0, y1, np.uint8(need), size, inv_units, conf_margin, out, conf)
        np.testing.assert_array_equal(out, want_d[y0:y1])
        np.testing.assert_array_equal(conf, want_c[y0:y1])


@pytest.mark.parametrize("invalid_frac", [0.0, 0.1, 0.3, 0.9, 1.0])
def test_fill_rows_equals_reference_at_any_density(rng, invalid_frac):
    d = rng.uniform(0, 30, (12, 31)).astype(np.float32)
    d[rng.random(d.shape) < invalid_frac] = np.nan
    out = np.empty_like(d)
    fill_rows(d, out)
    np.testing.assert_array_equal(out, fill_reference(d))
