"""The coarse-to-fine range kernel brackets numpy's percentiles within a histogram bin."""

from __future__ import annotations

import numpy as np
import pytest

from casnav.stereo._c2f_kernels import band_histogram_ranges, block_bounds


def test_band_ranges_bracket_numpys_percentiles_within_a_bin(rng):
    d = rng.uniform(0, 40, (30, 17)).astype(np.float32)
    d[rng.random(d.shape) < 0.3] = np.nan
    d[12:15] = np.nan  # a band with no valid value
    y0 = np.array([0, 5, 12, 20, 29], np.int64)
    y1 = np.array([8, 14, 15, 30, 30], np.int64)
    lo, hi, n = np.zeros(5), np.zeros(5), np.zeros(5, np.int64)
    band_histogram_ranges(d, y0, y1, 2.5, 0.125, lo, hi, n)
    for b in range(5):
        v = d[y0[b]:y1[b]]
        v = v[np.isfinite(v)]
        assert n[b] == v.size
        if v.size:
            plo, phi = np.percentile(v, (2.5, 97.5))
            s = np.sort(v)
            below = s[int(np.floor(0.025 * (v.size - 1)))]  # the ranks whose values bracket them
            above = s[int(np.ceil(0.975 * (v.size - 1)))]
            assert below - 0.125 <= lo[b] <= plo and phi <= hi[b] <= above + 0.125
            assert lo[b] % 0.125 == 0 and hi[b] % 0.125 == 0
    assert n[2] == 0


def reference_block_bounds(dc, h, lanes, row_margin, row_scale, q, bin_px, margin, nd, group):
    """The per-block ranges in numpy, as the matcher computed them until session 20."""
    n_blocks = -(-h // lanes)
    lo = np.zeros(n_blocks, np.int64)
    hi = np.full(n_blocks, nd, np.int64)
    b = np.arange(n_blocks)
    sy = 1.0 / row_scale
    y0 = np.floor(np.maximum(b * lanes - row_margin, 0) * sy).astype(np.int64)
    y1 = np.maximum(np.ceil(np.minimum((b + 1) * lanes + row_margin, h) * sy).astype(np.int64), y0 + 1)
    vlo, vhi, count = np.zeros(n_blocks), np.zeros(n_blocks), np.zeros(n_blocks, np.int64)
    band_histogram_ranges(dc, y0, y1, q, bin_px, vlo, vhi, count)
    seen = count > 0
    lo[seen] = np.clip(np.floor(vlo[seen]).astype(np.int64) - margin, 0, nd - 1)
    hi[seen] = np.maximum(np.minimum(np.ceil(vhi[seen]).astype(np.int64) + margin + 1, nd), lo[seen] + 1)
    starts = np.arange(0, n_blocks, group)
    sizes = np.diff(np.append(starts, n_blocks))
    return (np.repeat(np.minimum.reduceat(lo, starts), sizes), np.repeat(np.maximum.reduceat(hi, starts), sizes))


@pytest.mark.parametrize("h,row_scale,group", [(277, 4, 4), (100, 2, 4), (33, 4, 1), (16, 1, 2)])
def test_block_bounds_equal_the_numpy_reference(rng, h, row_scale, group):
    hc = -(-h // row_scale)
    dc = (rng.uniform(0, 50, (hc, 23)) * rng.uniform(0.2, 1.0, (hc, 1))).astype(np.float32)
    dc[rng.random(dc.shape) < 0.3] = np.nan
    dc[: max(hc // 5, 1)] = np.nan  # blocks with no valid value search the full range
    n_blocks = -(-h // 16)
    lo, hi = np.empty(n_blocks, np.int64), np.empty(n_blocks, np.int64)
    block_bounds(dc, h, 16, 4, row_scale, 1.0, 0.125, 2, 64, group, lo, hi)
    want_lo, want_hi = reference_block_bounds(dc, h, 16, 4, row_scale, 1.0, 0.125, 2, 64, group)
    np.testing.assert_array_equal(lo, want_lo)
    np.testing.assert_array_equal(hi, want_hi)
    assert (0 <= lo).all() and (lo < hi).all() and (hi <= 64).all()
