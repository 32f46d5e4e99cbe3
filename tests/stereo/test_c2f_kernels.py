"""The coarse-to-fine range kernel brackets numpy's percentiles within a histogram bin."""

from __future__ import annotations

import numpy as np

from casnav.stereo._c2f_kernels import band_histogram_ranges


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
