import numpy as np

from casnav.objects._seed_kernels import box_seed_keep, count_on_ground, fill_missing_depths


def _points(rng, n, w, h):
    """Points over and around a (h, w) image, some exactly at .5 (np.rint rounds half to even)."""
    p = np.column_stack([rng.uniform(-3, w + 3, n), rng.uniform(-3, h + 3, n)])
    p[: n // 5] = np.round(p[: n // 5]) + 0.5
    return p


def test_fill_missing_depths_matches_reference(rng):
    h, w = 30, 40
    depth_map = rng.uniform(1, 20, (h, w)).astype(np.float32)
    depth_map[rng.random(depth_map.shape) < 0.1] = np.nan
    pts = _points(rng, 200, w, h)
    z = rng.uniform(1, 20, 200)
    z[rng.random(200) < 0.5] = np.nan
    z[:3] = np.inf
    ref = z.copy()
    for i in range(len(z)):  # slow, obvious
        if not np.isfinite(ref[i]):
            x, y = int(np.rint(pts[i, 0])), int(np.rint(pts[i, 1]))
            ref[i] = depth_map[y, x] if 0 <= x < w and 0 <= y < h else np.nan
    fill_missing_depths(pts, depth_map, z)
    np.testing.assert_array_equal(z, ref)


def test_box_seed_keep_matches_reference(rng):
    h, w = 30, 40
    for trial in range(10):
        labels = rng.integers(0, 3, (h, w)).astype(np.uint16)
        ground = rng.random((h, w)) < 0.5
        seeds = _points(rng, 60, w, h)
        disp = rng.uniform(0, 4, 60)
        disp[:5] = np.nan
        min_d = (0.0, 1.5)[trial % 2]
        keep = np.empty(60, bool)
        box_seed_keep(seeds, labels, np.uint16(2), ground, disp, min_d, keep)
        ref = np.ones(60, bool)
        for k, (x, y) in enumerate(np.rint(seeds).astype(int)):  # slow, obvious
            if 0 <= x < w and 0 <= y < h:
                ref[k] = labels[y, x] == 2 or not ground[y, x]
            if min_d > 0 and not disp[k] >= min_d:
                ref[k] = True
        np.testing.assert_array_equal(keep, ref)


def test_count_on_ground_matches_reference(rng):
    h, w = 30, 40
    for trial in range(10):
        ground = rng.random((h, w)) < 0.5
        seeds = _points(rng, 60, w, h)
        disp = rng.uniform(0, 4, 60)
        disp[:5] = np.nan
        by_disparity, min_d = bool(trial % 2), (0.0, 1.5)[trial % 3 == 0]
        n = count_on_ground(seeds, ground, disp, by_disparity, min_d)
        xi = np.clip(np.rint(seeds[:, 0]).astype(int), 0, w - 1)
        yi = np.clip(np.rint(seeds[:, 1]).astype(int), 0, h - 1)
        on = ground[yi, xi]
        if by_disparity:
            on &= disp >= min_d
        assert n == on.sum()
