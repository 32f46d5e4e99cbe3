"""The shared median kernel against numpy's, bit for bit."""

import numpy as np

from casnav._stat_kernels import median, median_sorted


def test_median_equals_numpys_bit_for_bit(rng):
    for n in list(range(1, 12)) + [64, 65, 499]:
        v = rng.uniform(0.5, 1.5, n) * rng.choice([1.0, 1e-3, 1e3], n)
        assert median(v) == np.median(v)
        assert median_sorted(np.sort(v)) == np.median(v)
    v = np.array([1.0, 1.0 + 2.0 ** -52])  # a mean of two neighbours that rounds
    assert median(v) == np.median(v)
    assert np.isnan(median(np.zeros(0))) and np.isnan(median_sorted(np.zeros(0)))
