import numpy as np

from casnav.objects.stats import median


def test_median_equals_numpy_median(rng):
    for dtype in (np.float32, np.float64):
        for n in range(1, 40):
            x = (rng.normal(size=n) * rng.uniform(0.1, 1000)).astype(dtype)
            assert median(x) == float(np.median(x)), (dtype, n)
    assert median(np.array([3.0, 1.0, 2.0, 10.0])) == 2.5
    assert median(np.array([[4.0, 1.0], [2.0, 3.0]])) == 2.5  # flattened, as np.median
