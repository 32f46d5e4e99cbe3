from collections import deque

import cv2
import numpy as np
import pytest

from casnav.objects._mask_kernels import (count_near_label, extend_down, ground_gradient, grow_region, label_depths,
                                          profile_box)


def reference_grow(depth, blocked, labels, seeds, label, z_lo, z_hi, step_abs, step_rel, x0, y0, x1, y1,
                   step_z2=0.0):
    """Slow, obvious BFS."""
    h, w = depth.shape
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)

    def ok(y, x):
        return (y0 <= y < y1 and x0 <= x < x1 and labels[y, x] == 0 and not blocked[y, x]
                and np.isfinite(depth[y, x]) and z_lo <= depth[y, x] <= z_hi)

    q = deque()
    n = 0
    for y, x in seeds:
        if ok(y, x):
            labels[y, x] = label
            q.append((y, x))
            n += 1
    while q:
        y, x = q.popleft()
        for ny, nx in ((y - 1, x), (y + 1, x), (y, x - 1), (y, x + 1)):
            z = float(depth[y, x])
            if ok(ny, nx) and abs(depth[ny, nx] - z) <= max(step_abs + step_rel * z, step_z2 * z * z):
                labels[ny, nx] = label
                q.append((ny, nx))
                n += 1
    return n


def random_walk_depth(rng, z0_m, step_m, axis, invalid_frac):
    """(40, 50) float32 depth, m: a random walk from z0_m along ``axis``, ``invalid_frac`` NaN."""
    depth = (z0_m + np.cumsum(rng.normal(0, step_m, (40, 50)), axis=axis)).astype(np.float32)
    depth[rng.random(depth.shape) < invalid_frac] = np.nan
    return depth


def test_grow_region_matches_reference(rng):
    for trial in range(5):
        depth = random_walk_depth(rng, 5, 0.08, 1, 0.05)
        blocked = rng.random(depth.shape) < 0.05
        seeds = np.column_stack([rng.integers(0, 40, 6), rng.integers(0, 50, 6)]).astype(np.int64)
        a = np.zeros(depth.shape, np.uint16)
        a[rng.random(depth.shape) < 0.02] = 7  # taken by another object
        b = a.copy()
        step_z2 = 0.0 if trial % 2 else 0.006  # the disparity floor: 0.15 m at 5 m
        args = (3, 4.0, 6.5, 0.1, 0.01, 5, 2, 45, 38, step_z2)
        n_k = grow_region(depth, blocked, a, seeds, np.uint16(3), *args[1:])
        n_r = reference_grow(depth, blocked, b, seeds, 3, *args[1:])
        assert n_k == n_r
        np.testing.assert_array_equal(a, b)
        assert n_k > 0 or trial < 5


def test_grow_region_stops_at_depth_step():
    depth = np.full((20, 20), 10.0, np.float32)
    depth[:, 10:] = 5.0  # a step of 5 m
    labels = np.zeros((20, 20), np.uint16)
    n = grow_region(depth, np.zeros((20, 20), bool), labels, np.array([[5, 15]], np.int64),
                    np.uint16(1), 0.0, 100.0, 0.2, 0.0, 0, 0, 20, 20)
    assert n == 200
    assert (labels[:, 10:] == 1).all() and (labels[:, :10] == 0).all()


def reference_ground_gradient(d, dy, thresh):
    """The vertical-gradient ground test in numpy/OpenCV (cv2.blur of the filled map over cv2.blur
    of the validity, then the gradients over dy rows above and below)."""
    valid = np.isfinite(d)
    filled = np.where(valid, d, 0).astype(np.float32)
    num = cv2.blur(filled, (5, 1), borderType=cv2.BORDER_REPLICATE)
    den = cv2.blur(valid.astype(np.float32), (5, 1), borderType=cv2.BORDER_REPLICATE)
    with np.errstate(invalid="ignore", divide="ignore"):
        smooth = np.where(den > 0, num / np.maximum(den, 1e-6), np.nan)
    up = np.full_like(smooth, np.nan)
    down = np.full_like(smooth, np.nan)
    up[dy:] = (smooth[dy:] - smooth[:-dy]) / dy
    down[:-dy] = (smooth[dy:] - smooth[:-dy]) / dy
    return np.nan_to_num(np.fmin(up, down), nan=0.0) >= thresh


@pytest.mark.parametrize("dy", [1, 3, 5])
def test_ground_gradient_matches_reference(rng, dy):
    thresh = np.float32(0.5 * 0.075 / 1.6)
    for trial in range(6):
        h, w = int(rng.integers(8, 60)), int(rng.integers(3, 70))
        rows = np.arange(h, dtype=np.float32)[:, None]
        # a ground ramp (gradient near the threshold), an upright object, noise and holes
        d = (rows * thresh * rng.uniform(0.5, 1.5) + rng.normal(0, 0.02, (h, w))).astype(np.float32)
        d[:, : w // 3] = np.float32(rng.uniform(1, 5))
        d[rng.random(d.shape) < 0.15] = np.nan
        if trial == 0:
            d[:, 1] = np.inf
        out = np.empty(d.shape, bool)
        ground_gradient(d, dy, thresh, out)
        np.testing.assert_array_equal(out, reference_ground_gradient(d, dy, thresh))
        assert 0 < out.sum() < out.size or h <= 2 * dy


def test_grow_region_far_away_follows_disparity_steps():
    # a far surface at 15 m with disparity noise: 0.4-m steps between neighbours, more than
    # step_abs + step_rel * z = 0.15 + 0.01 * 15.4 m; with f*B = 16.5 px*m one 0.15-px disparity
    # step at 15 m is 15² * 0.15 / 16.5 = 2 m
    depth = np.full((10, 30), 15.0, np.float32)
    depth[:, 1::2] = 15.4
    depth[:, 20:] = 40.0  # the background behind it: a step of 25 m
    seeds = np.array([[5, 3]], np.int64)
    plain = np.zeros(depth.shape, np.uint16)
    grow_region(depth, np.zeros(depth.shape, bool), plain, seeds, np.uint16(1), 10.0, 50.0, 0.15, 0.01,
                0, 0, 30, 10)
    assert (plain == 1).sum() == 10 and (plain[:, 3] == 1).all()  # its own column only
    floor = np.zeros(depth.shape, np.uint16)
    n = grow_region(depth, np.zeros(depth.shape, bool), floor, seeds, np.uint16(1), 10.0, 50.0, 0.15, 0.01,
                    0, 0, 30, 10, 0.15 / 16.5)
    assert n == 200 and (floor[:, :20] == 1).all() and (floor[:, 20:] == 0).all()


def reference_extend_down(depth, ground, labels, label, x0, y0, x1, y1, rows_px, step_abs, step_rel):
    """Slow, obvious: each column walked down from its lowest ``label`` pixel."""
    added = 0
    for x in range(x0, x1):
        ys = [y for y in range(y0, y1) if labels[y, x] == label]
        if not ys:
            continue
        y, z_ref = ys[-1], float(depth[ys[-1], x])
        for _ in range(rows_px):
            y += 1
            if y >= y1 or labels[y, x] != 0 or not ground[y, x]:
                break
            z = float(depth[y, x])
            if not abs(z - z_ref) <= step_abs + step_rel * z_ref:
                break
            labels[y, x] = label
            z_ref = z
            added += 1
    return added


def test_extend_down_matches_reference(rng):
    for trial in range(10):
        depth = random_walk_depth(rng, 4, 0.05, 0, 0.03)
        ground = rng.random(depth.shape) < 0.9
        a = np.zeros(depth.shape, np.uint16)
        a[5:20, 10:30] = 3  # the object
        a[rng.random(depth.shape) < 0.05] = 9  # another one's pixels
        b = a.copy()
        args = (5, 2, 45, 38, int(rng.integers(0, 25)), 0.1, 0.01 * trial)
        n_k = extend_down(depth, ground, a, np.uint16(3), *args)
        n_r = reference_extend_down(depth, ground, b, 3, *args)
        assert n_k == n_r
        np.testing.assert_array_equal(a, b)
        assert n_k > 0 or args[4] == 0


def reference_profile_box(labels, label, x0, y0, x1, y1, frac):
    """Slow, obvious: the label's column and row counts, each profile's pixel-weighted median."""
    sub = labels[y0:y1, x0:x1] == label
    if not sub.any():
        return None

    def typical(counts):
        c = sorted(int(v) for v in counts if v > 0)
        total = sum(c)
        return float(next(v for k, v in enumerate(c) if sum(c[:k + 1]) >= total / 2))

    col_n, row_n = sub.sum(axis=0), sub.sum(axis=1)
    cols = [k for k, v in enumerate(col_n) if v > frac * typical(col_n)]
    rows = [k for k, v in enumerate(row_n) if v > frac * typical(row_n)]
    return (x0 + cols[0], y0 + rows[0], x0 + cols[-1] + 1, y0 + rows[-1] + 1), int(sub.sum())


def test_profile_box_matches_reference(rng):
    for trial in range(20):
        labels = np.zeros((40, 50), np.uint16)
        labels[rng.random(labels.shape) < 0.05] = 2
        ya, xa = rng.integers(0, 30, 2)
        labels[ya:ya + int(rng.integers(1, 15)), xa:xa + int(rng.integers(1, 25))] = 4  # a body, and a leak
        labels[ya:ya + 2, xa:xa + 40] = np.where(rng.random((2, len(range(xa, min(xa + 40, 50))))) < 0.5, 4,
                                                 labels[ya:ya + 2, xa:xa + 40])
        frac = (0.0, 0.25, 0.5, 0.9)[trial % 4]
        win = (3, 1, 47, 39) if trial % 3 else (0, 0, 50, 40)
        box = np.empty(4, np.int64)
        n = profile_box(labels, np.uint16(4), *win, frac, box)
        ref = reference_profile_box(labels, 4, *win, frac)
        if ref is None:
            assert n == 0
        else:
            assert (tuple(box), n) == ref
    empty = np.zeros((10, 10), np.uint16)
    assert profile_box(empty, np.uint16(1), 0, 0, 10, 10, 0.25, np.empty(4, np.int64)) == 0


def test_count_near_label_equals_dilation(rng):
    for trial in range(12):
        labels = np.zeros((50, 60), np.uint16)
        labels[rng.random(labels.shape) < 0.01] = 5
        ya, xa = rng.integers(0, 40, 2)
        labels[ya:ya + 12, xa:xa + 8] = 5  # the nearer mask
        labels[rng.random(labels.shape) < 0.05] = 2  # another label
        r = int(rng.integers(0, 6))
        disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        x0, y0 = int(rng.integers(0, 15)), int(rng.integers(0, 15))
        x1, y1 = int(rng.integers(x0 + 1, 61)), int(rng.integers(y0 + 1, 51))
        xs, ys = rng.integers(0, 60, 40), rng.integers(0, 50, 40)
        near = cv2.dilate((labels[y0:y1, x0:x1] == 5).astype(np.uint8), disk) > 0
        inside = (xs >= x0) & (xs < x1) & (ys >= y0) & (ys < y1)
        ref = int(near[ys[inside] - y0, xs[inside] - x0].sum())
        assert count_near_label(labels, np.uint16(5), x0, y0, x1, y1, disk, xs, ys) == ref


def test_label_depths_equal_the_masked_window(rng):
    depth = rng.uniform(1, 20, (30, 40)).astype(np.float32)
    labels = rng.integers(0, 4, (30, 40)).astype(np.uint16)
    out = np.empty(25 * 30, np.float32)
    n = label_depths(depth, labels, np.uint16(3), 5, 2, 35, 27, out)
    np.testing.assert_array_equal(out[:n], depth[2:27, 5:35][labels[2:27, 5:35] == 3])
