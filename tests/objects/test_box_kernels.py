import numpy as np

from casnav.objects._box_kernels import best_centroid_box, log_depth_mode, refine_centre


def reference_best_centroid_box(points, keys, half_w, half_h):
    """Slow, obvious: argsort each row's keys, centroid of the first 3, count, first best."""
    best, best_c = -1, None
    for row in keys:
        idx = np.argsort(row, kind="stable")[:3]
        c = points[idx].mean(axis=0)
        count = int(np.sum((np.abs(points[:, 0] - c[0]) < half_w) & (np.abs(points[:, 1] - c[1]) < half_h)))
        if count > best:
            best, best_c = count, c
    return best, best_c


def test_best_centroid_box_matches_reference(rng):
    for trial in range(20):
        n = int(rng.integers(4, 60))
        points = np.column_stack([rng.uniform(0, 320, n), rng.uniform(0, 240, n)])
        if trial % 2:  # a cluster among outliers
            points[: n // 2] = rng.normal((100, 80), (6, 15), (n // 2, 2))
        keys = rng.random((int(rng.integers(1, 80)), n))
        if trial % 5 == 0:
            keys[:, :n // 2] = np.round(keys[:, :n // 2], 1)  # equal keys: the lower index first
        half_w, half_h = rng.uniform(3, 40), rng.uniform(5, 60)
        c = np.empty(2)
        count = best_centroid_box(points, keys, half_w, half_h, c)
        ref_count, ref_c = reference_best_centroid_box(points, keys, half_w, half_h)
        assert count == ref_count
        assert np.array_equal(c, ref_c)  # bit for bit, as numpy's mean


def reference_log_depth_mode(logz, lo, bin_width):
    """Slow, obvious: histogram, smoothed counts, first best bin, median of it and its neighbours."""
    bins = [int(np.floor((v - lo) / bin_width)) for v in logz]
    counts = [bins.count(b) for b in range(max(bins) + 1)]
    smooth = [sum(counts[max(b - 1, 0):b + 2]) for b in range(len(counts))]
    best = smooth.index(max(smooth))
    return float(np.median([v for v, b in zip(logz, bins) if abs(b - best) <= 1]))


def test_log_depth_mode_matches_reference(rng):
    lo, bin_width = np.log(0.3), 0.1
    for trial in range(30):
        n = int(rng.integers(1, 80))
        z = rng.uniform(0.3, 30, n)
        if trial % 2:  # an object among scattered depths
            z[: n // 2] = rng.normal(6, 0.2, n // 2).clip(0.3, 30)
        if trial % 3 == 0:  # equal values, an even count
            z[-2:] = z[0]
        logz = np.log(z)
        assert log_depth_mode(logz, lo, bin_width) == reference_log_depth_mode(logz, lo, bin_width)


def reference_refine_centre(points, half_w, half_h, centre):
    """Slow, obvious: the inliers, the box at their median, kept when it holds as many."""
    def inside(c):
        return (np.abs(points[:, 0] - c[0]) < half_w) & (np.abs(points[:, 1] - c[1]) < half_h)
    inl = inside(centre)
    if inl.any():
        refined = np.array([np.median(points[inl, 0]), np.median(points[inl, 1])])
        if inside(refined).sum() >= inl.sum():
            return refined, inside(refined)
    return centre, inl


def test_refine_centre_matches_reference(rng):
    for trial in range(30):
        n = int(rng.integers(1, 60))
        points = np.column_stack([rng.uniform(0, 320, n), rng.uniform(0, 240, n)])
        points[: n // 2] = rng.normal((100, 80), (6, 15), (n // 2, 2))
        centre = np.array([100.0, 80.0]) + rng.normal(0, 8, 2)
        if trial % 7 == 0:
            centre += 500  # no inliers
        half_w, half_h = rng.uniform(3, 40), rng.uniform(5, 60)
        ref_c, ref_inl = reference_refine_centre(points, half_w, half_h, centre.copy())
        inl = np.empty(n, bool)
        count = refine_centre(points, half_w, half_h, centre, inl)
        assert np.array_equal(centre, ref_c) and np.array_equal(inl, ref_inl) and count == ref_inl.sum()
