"""KLT kernels against slow references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from casnav.motion import _klt_kernels as KK


def ref_tensor(img, x, y, half):
    im = img.astype(np.float64)
    h, w = im.shape
    cx, cy = int(np.floor(x + 0.5)), int(np.floor(y + 0.5))
    g = np.zeros(3)
    for yy in range(cy - half, cy + half + 1):
        for xx in range(cx - half, cx + half + 1):
            if 1 <= yy <= h - 2 and 1 <= xx <= w - 2:
                gx = (im[yy, xx + 1] - im[yy, xx - 1]) / 2
                gy = (im[yy + 1, xx] - im[yy - 1, xx]) / 2
                g += [gx * gx, gx * gy, gy * gy]
    return g


def test_structure_tensors_match_reference(rng):
    img = rng.integers(0, 256, (40, 50), dtype=np.uint8)
    pts = rng.uniform(-1, 51, (60, 2))
    got = KK.structure_tensors(img, pts, 3)
    want = np.array([ref_tensor(img, x, y, 3) for x, y in pts])
    np.testing.assert_allclose(got, want, rtol=1e-12)


@pytest.mark.parametrize("half", [0, 1, 4, 10])
def test_structure_tensors_equal_the_float_reference_bit_for_bit(rng, half):
    """Integer sums scaled once give the very bits of the float sums, also for windows cut by
    the border and points far outside the image (no window pixel: zeros)."""
    img = rng.integers(0, 256, (31, 45), dtype=np.uint8)
    img[:8, :8] = 255
    pts = np.vstack([rng.uniform(-15, 60, (200, 2)), [[-400.0, 10.0], [10.0, -400.0], [500.0, 500.0], [0.5, 0.5]]])
    got = KK.structure_tensors(img, pts, half)
    want = np.array([ref_tensor(img, x, y, half) for x, y in pts])
    np.testing.assert_array_equal(got, want)


def test_localisation_covariance_shape():
    s = 0.5
    # isotropic corner: sigma² I
    c = KK.localisation_covariance(np.array([[100.0, 0.0, 100.0]]), s, 100.0)
    np.testing.assert_allclose(c[0], [0.25, 0, 0.25], atol=1e-12)
    # rotated anisotropic tensor: covariance = s² λ_max G⁻¹
    th = 0.3
    Rm = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    G = Rm @ np.diag([400.0, 16.0]) @ Rm.T
    c = KK.localisation_covariance(np.array([[G[0, 0], G[0, 1], G[1, 1]]]), s, 100.0)[0]
    want = s * s * 400.0 * np.linalg.inv(G)
    np.testing.assert_allclose([c[0], c[1], c[2]], [want[0, 0], want[0, 1], want[1, 1]], rtol=1e-9)
    # a pure edge is capped at max_anisotropy along the edge; flat windows are isotropic and capped
    c = KK.localisation_covariance(np.array([[0.0, 0.0, 50.0], [0.0, 0.0, 0.0]]), s, 100.0)
    np.testing.assert_allclose(c, [[0.25 * 100, 0, 0.25], [25.0, 0, 25.0]], atol=1e-9)


def test_window_disparity_range_matches_reference(rng):
    d = rng.uniform(0.5, 8, (30, 40)).astype(np.float32)
    d[10:14, 10:14] = np.nan
    pts = rng.uniform(-1, 41, (80, 2))
    hi, lo, bad = KK.window_disparity_range(d, pts, 2)
    for i, (x, y) in enumerate(pts):
        cx, cy = int(np.floor(x + 0.5)), int(np.floor(y + 0.5))
        vals, inv = [], False
        for yy in range(cy - 2, cy + 3):
            for xx in range(cx - 2, cx + 3):
                if 0 <= yy < 30 and 0 <= xx < 40 and np.isfinite(d[yy, xx]):
                    vals.append(d[yy, xx])
                else:
                    inv = True
        assert bad[i] == inv
        if vals:
            assert hi[i] == max(vals) and lo[i] == min(vals)
        else:
            assert np.isnan(hi[i]) and np.isnan(lo[i])


@pytest.mark.parametrize("radius", [0, 1, 4])
def test_window_disparity_range_at_and_beyond_the_border(rng, radius):
    """Windows cut by the border or wholly outside it are invalid; what they hold of the image
    still gives the range."""
    d = rng.uniform(0.5, 8, (12, 15)).astype(np.float32)
    d[3, 4] = np.nan
    pts = np.array([[-0.6, 5.0], [-40.0, 5.0], [5.0, -40.0], [60.0, 60.0], [14.4, 11.4], [14.6, 5.0], [4.0, 3.0],
                    [7.0, 7.0], [0.0, 0.0]])
    hi, lo, bad = KK.window_disparity_range(d, pts, radius)
    for i, (x, y) in enumerate(pts):
        cx, cy = int(np.floor(x + 0.5)), int(np.floor(y + 0.5))
        ys, xs = np.arange(cy - radius, cy + radius + 1), np.arange(cx - radius, cx + radius + 1)
        inside = ((ys >= 0) & (ys < 12))[:, None] & ((xs >= 0) & (xs < 15))[None, :]
        vals = np.array([d[yy, xx] for yy in ys for xx in xs if 0 <= yy < 12 and 0 <= xx < 15])
        finite = vals[np.isfinite(vals)]
        assert bad[i] == (not inside.all() or len(finite) < len(vals))
        if len(finite):
            assert (hi[i], lo[i]) == (finite.max(), finite.min())
        else:
            assert np.isnan(hi[i]) and np.isnan(lo[i])


def test_edge_normals_point_from_far_to_near():
    d = np.full((40, 40), 1.0, np.float32)
    d[:, 20:] = 5.0                      # near surface on the right
    d[:5, :20] = np.nan                  # invalid = far
    pts = np.array([[19.6, 20.0], [20.0, 30.0], [5.0, 20.0]])
    normal, near, far_thin = KK.edge_normals(d, pts, 3, 0.25, 9)
    np.testing.assert_allclose(normal[:2], [[1.0, 0.0], [1.0, 0.0]], atol=1e-9)
    np.testing.assert_allclose(near[:2], [5.0, 5.0])
    assert np.all(np.isnan(normal[2]))   # one side only: no contour
    assert near[2] == 1.0
    assert np.all(np.isnan(far_thin))    # the near side runs to the image border: no thin structure


def ref_near_run(d, x, y, nrm, mid, radius):
    """Near pixels (> mid) met walking from (x, y) along nrm: the run's length, the first
    within 2 radius steps (0 if none); a run reaching the border counts as long (10**6)."""
    run, k = 0, 0
    while True:
        xx, yy = int(np.floor(x + k * nrm[0] + 0.5)), int(np.floor(y + k * nrm[1] + 0.5))
        if not (0 <= xx < d.shape[1] and 0 <= yy < d.shape[0]):
            return 10 ** 6 if run else 0
        if np.isfinite(d[yy, xx]) and d[yy, xx] > mid:
            run += 1
        elif run or k >= 2 * radius:
            return run
        k += 1


@pytest.mark.parametrize("width_px", [1, 3, 5, 8, 9, 12])
def test_edge_normals_give_the_far_side_only_beside_structures_thinner_than_the_window(width_px):
    d = np.full((40, 60), 1.0, np.float32)
    d[:, 30:30 + width_px] = 6.0                   # a vertical post width_px wide at x = 30
    d[:, 50:] = 2.0                                # a farther wall further right
    d[10, 20:30] = np.nan                          # invalid far pixels do not count in the far mean
    pts = np.array([[27.0, 10.0], [26.0, 20.0], [31.0 + width_px, 20.0], [45.0, 20.0]])
    normal, near, far_thin = KK.edge_normals(d, pts, 4, 0.25, 9)
    for i, (x, y) in enumerate(pts.astype(int)):
        win = d[max(y - 4, 0):y + 5, max(x - 4, 0):x + 5]
        fin = win[np.isfinite(win)]
        lo, hi = max(fin.min(), 0.25), fin.max()
        mid = 0.5 * (lo + hi)
        thin = (hi > lo and np.isfinite(normal[i, 0])
                and 0 < ref_near_run(d, x, y, normal[i], mid, 4) < 9)
        if thin:
            assert far_thin[i] == pytest.approx(max(fin[fin <= mid].mean(), 0.25)), i
        else:
            assert np.isnan(far_thin[i]), i
    # left of the post (normal to the right) and right of it (normal to the left): thin below 9 px
    assert np.isfinite(far_thin[:3]).all() == (width_px < 9)
    if width_px < 9:
        assert far_thin[0] == pytest.approx(1.0)  # the far side's mean, the invalid pixels left out
    assert np.isnan(far_thin[3])                   # no depth edge in reach
    assert np.all(np.isnan(KK.edge_normals(d, pts, 4, 0.25, 0)[2]))  # thin_px 0: never


def ref_edge_normals(d, pts, radius, min_disparity, thin_px):
    """edge_normals written out in float64 Python, the window read pixel by pixel and the walk
    along the normal to the end of the run."""
    h, w = d.shape
    n = len(pts)
    normal, d_near, d_far_thin = np.full((n, 2), np.nan), np.full(n, np.nan), np.full(n, np.nan)
    for i, (px, py) in enumerate(pts):
        cx, cy = int(np.floor(px + 0.5)), int(np.floor(py + 0.5))
        win = [(x, y, float(d[y, x])) for y in range(max(cy - radius, 0), min(cy + radius + 1, h))
               for x in range(max(cx - radius, 0), min(cx + radius + 1, w))]
        valid = [v for _, _, v in win if v == v]
        if not valid:
            continue
        hi, lo = max(valid), max(min(valid), min_disparity)
        mid = 0.5 * (hi + lo)
        near = [(x, y, v) for x, y, v in win if v == v and (v > mid or hi == lo)]
        far = [(x, y, v) for x, y, v in win if not (v == v and (v > mid or hi == lo))]
        if not near:
            continue
        nx, ny, s = 0.0, 0.0, 0.0
        for x, y, v in near:
            nx, ny, s = nx + x, ny + y, s + v
        d_near[i] = s / len(near)
        if not far:
            continue
        fx, fy, sf, nfv = 0.0, 0.0, 0.0, 0
        for x, y, v in far:
            fx, fy = fx + x, fy + y
            if v == v:
                sf, nfv = sf + v, nfv + 1
        vx, vy = nx / len(near) - fx / len(far), ny / len(near) - fy / len(far)
        norm = math.sqrt(vx * vx + vy * vy)
        if norm > 0.0:
            vx, vy = vx / norm, vy / norm
            normal[i] = vx, vy
            if thin_px > 0 and nfv > 0 and ref_near_run(d, cx, cy, (vx, vy), mid, radius) < thin_px:
                d_far_thin[i] = max(sf / nfv, min_disparity)
    return normal, d_near, d_far_thin


@pytest.mark.parametrize("radius, thin_px", [(4, 13), (2, 3), (4, 0)])
def test_edge_normals_equal_the_reference_bit_for_bit(rng, radius, thin_px):
    """Posts and a wide near block (long runs: the walk stops at thin_px), holes, the border."""
    d = rng.uniform(1.0, 1.5, (50, 70)).astype(np.float32)
    for x0, width in ((10, 2), (25, 5), (40, 25)):
        d[5:45, x0:x0 + width] = rng.uniform(5.0, 6.0, (40, width))
    d[20:24, 12:30] = np.nan
    d[:3, :] = 0.1  # below min_disparity
    pts = np.vstack([rng.uniform(-6, 76, (400, 2)), [[-10.0, 5.0], [5.0, 80.0], [0.4, 0.4], [69.6, 49.6]]])
    for got, want in zip(KK.edge_normals(d, pts, radius, 0.25, thin_px), ref_edge_normals(d, pts, radius, 0.25, thin_px)):
        np.testing.assert_array_equal(got, want)


def test_laplacian_difference_mean_abs_matches_filter2d():
    import cv2

    rng = np.random.default_rng(11)
    mask = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float64)
    for shape in ((3, 3), (7, 12), (60, 81), (240, 320)):
        img = rng.integers(0, 256, shape).astype(np.uint8)
        ref = np.abs(cv2.filter2D(img.astype(np.float64), cv2.CV_64F, mask)[1:-1, 1:-1]).mean()
        assert KK.laplacian_difference_mean_abs(img) == ref
        # the exact integer mean, also with the extreme responses of saturated and black parts
        img[: shape[0] // 2, : shape[1] // 3] = 255
        img[shape[0] // 2:, shape[1] // 2:] = 0
        r = ref_laplacian_block_mean_abs(img, 1)
        assert KK.laplacian_difference_mean_abs(img) == int(r.sum()) / r.size


def test_laplacian_block_mean_abs_matches_a_tiled_reference():
    import cv2

    rng = np.random.default_rng(12)
    mask = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float64)
    for shape, block in (((7, 12), 2), ((60, 81), 16), ((50, 40), 5), ((17, 17), 16), ((17, 40), 16)):
        img = rng.integers(0, 256, shape).astype(np.uint8)
        resp = np.abs(cv2.filter2D(img.astype(np.float64), cv2.CV_64F, mask)[1:-1, 1:-1])
        by, bx = resp.shape[0] // block, resp.shape[1] // block
        ref = np.array([[resp[i * block:(i + 1) * block, j * block:(j + 1) * block].mean() for j in range(bx)]
                        for i in range(by)]).reshape(by, bx)
        got = KK.laplacian_block_mean_abs(img, block)
        assert got.shape == (by, bx)
        np.testing.assert_array_equal(got, ref)


def ref_select_corners(score, mask, max_corners, quality, min_distance):
    """Shi–Tomasi selection written out: candidates, strongest first (equal scores: later
    pixel first), greedy spacing against every kept corner."""
    h, w = score.shape
    best = score[mask > 0].max() if (mask > 0).any() else 0.0
    cand = []
    for y in range(1, h - 1):
        for x in range(1, w - 1):
            v = score[y, x]
            if mask[y, x] and v > best * quality and v >= score[y - 1:y + 2, x - 1:x + 2].max():
                cand.append((-v, -(y * w + x), x, y))
    cand.sort()
    kept = []
    for _, _, x, y in cand:
        if len(kept) >= max_corners:
            break
        if all((x - a) ** 2 + (y - b) ** 2 >= min_distance ** 2 for a, b in kept):
            kept.append((x, y))
    return np.array(kept, np.float32).reshape(-1, 2)


def test_select_corners_matches_reference_and_opencv():
    import cv2

    rng = np.random.default_rng(4)
    for shape, md, want in (((30, 40), 3.0, 50), ((60, 80), 7.0, 200), ((60, 80), 4.5, 12)):
        img = cv2.GaussianBlur(rng.integers(0, 256, shape).astype(np.uint8), (3, 3), 0.8)
        img[5:15, 5:15] = 200  # flat block: equal scores inside
        mask = np.full(shape, 255, np.uint8)
        mask[:, : shape[1] // 3] = 0
        score = cv2.cornerMinEigenVal(img, 5, ksize=3)
        got = KK.select_corners(score, mask, want, 0.01, md)
        np.testing.assert_array_equal(got, ref_select_corners(score, mask, want, 0.01, md))
        cv = cv2.goodFeaturesToTrack(img, want, 0.01, md, mask=mask, blockSize=5).reshape(-1, 2)
        np.testing.assert_array_equal(got, cv)  # the same corners in the same order as OpenCV
        assert 0 < len(got) <= want
    empty = np.zeros((20, 20), np.uint8)
    assert KK.select_corners(cv2.cornerMinEigenVal(empty, 5, ksize=3), np.full((20, 20), 255, np.uint8), 10,
                             0.01, 3.0).shape == (0, 2)


def test_select_corners_matches_reference_on_plateaus_and_tiny_images():
    # quantised scores make 3x3 plateaus (ties everywhere), random masks, images down to 1x1:
    # the separable 3x3 maximum and the candidate order must still be the reference's
    rng = np.random.default_rng(11)
    for _ in range(150):
        h, w = (int(v) for v in rng.integers(1, 24, 2))
        score = (np.round(rng.random((h, w)) * rng.choice([3, 8, 1000])) / 8).astype(np.float32)
        if rng.random() < 0.3:  # a zero eigenvalue's rounding: some scores slightly below 0
            score[rng.random((h, w)) < 0.3] = -np.float32(1e-7)
        mask = np.where(rng.random((h, w)) < 0.8, 255, 0).astype(np.uint8)
        want, md = int(rng.integers(1, 40)), float(rng.choice([1.0, 2.0, 3.5]))
        np.testing.assert_array_equal(KK.select_corners(score, mask, want, 0.01, md),
                                      ref_select_corners(score, mask, want, 0.01, md))


def ref_free_mask(shape, xi, yi, element, border):
    """The obvious way: dilate the taken pixels by the element with OpenCV, invert, blank the border."""
    import cv2

    taken = np.zeros(shape, np.uint8)
    taken[yi, xi] = 1
    mask = np.where(cv2.dilate(taken, element) > 0, 0, 255).astype(np.uint8)
    mask[:border] = 0
    mask[-border:] = 0
    mask[:, :border] = 0
    mask[:, -border:] = 0
    return mask


def test_free_mask_equals_dilation_of_the_taken_pixels():
    import cv2

    rng = np.random.default_rng(1)
    for shape in [(240, 320), (9, 7), (3, 50)]:
        for r in (1, 3, 20):
            element = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
            for n in (0, 1, 60):
                for border in (1, 4):
                    xi, yi = rng.integers(0, shape[1], n), rng.integers(0, shape[0], n)
                    got = KK.free_mask(shape[0], shape[1], xi, yi, element, border)
                    np.testing.assert_array_equal(got, ref_free_mask(shape, xi, yi, element, border))
    # an asymmetric element is stamped reflected, as dilation does
    element = np.zeros((5, 5), np.uint8)
    element[2, 2:] = 1
    xi, yi = np.array([10]), np.array([10])
    got = KK.free_mask(20, 20, xi, yi, element, 1)
    np.testing.assert_array_equal(got, ref_free_mask((20, 20), xi, yi, element, 1))
    assert got[10, 8] == 0 and got[10, 12] == 255


def ref_patch_means(integral, pts, side):
    """The numpy version the kernel replaced (clip, gather, divide)."""
    h, w = integral.shape[0] - 1, integral.shape[1] - 1
    c = np.rint(np.asarray(pts, np.float64).reshape(-1, 2)).astype(np.int64)
    r0 = side // 2
    x0, x1 = np.clip(c[:, 0] - r0, 0, w), np.clip(c[:, 0] - r0 + side, 0, w)
    y0, y1 = np.clip(c[:, 1] - r0, 0, h), np.clip(c[:, 1] - r0 + side, 0, h)
    area = np.maximum((x1 - x0) * (y1 - y0), 1)
    s = integral[y1, x1] - integral[y0, x1] - integral[y1, x0] + integral[y0, x0]
    return s.astype(np.float64) / area


@pytest.mark.parametrize("side", [1, 4, 25])
def test_patch_means_equal_the_numpy_reference_bit_for_bit(rng, side):
    import cv2

    img = rng.integers(0, 256, (37, 53), dtype=np.uint8)
    pts = np.vstack([rng.uniform(-30, 80, (300, 2)), [[0.5, 1.5], [2.5, -0.5], [52.5, 36.5], [-40, -40]]])
    pts = np.vstack([pts, np.rint(pts[:50]) + 0.5])  # exact halves: rounded to even
    integral = cv2.integral(img)
    got = KK.patch_means(integral, pts, side)
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, ref_patch_means(integral, pts, side))


def ref_laplacian_block_mean_abs(img, block):
    """The direct 3x3 stencil at every interior pixel and a per-tile sum, in integers."""
    im = img.astype(np.int64)
    r = np.abs(im[:-2, :-2] + im[:-2, 2:] + im[2:, :-2] + im[2:, 2:]
               - 2 * (im[:-2, 1:-1] + im[2:, 1:-1] + im[1:-1, :-2] + im[1:-1, 2:]) + 4 * im[1:-1, 1:-1])
    by, bx = r.shape[0] // block, r.shape[1] // block
    tiles = r[:by * block, :bx * block].reshape(by, block, bx, block).sum(axis=(1, 3))
    return tiles / float(block * block)


def test_laplacian_block_mean_abs_equals_the_direct_stencil_bit_for_bit(rng):
    for shape, block in (((3, 3), 1), ((7, 12), 2), ((61, 83), 5), ((240, 320), 16), ((17, 40), 16), ((16, 40), 16)):
        img = rng.integers(0, 256, shape).astype(np.uint8)
        img[: shape[0] // 2, : shape[1] // 3] = 255  # saturated and black parts: the extreme responses
        img[shape[0] // 2:, shape[1] // 2:] = 0
        got = KK.laplacian_block_mean_abs(img, block)
        np.testing.assert_array_equal(got, ref_laplacian_block_mean_abs(img, block))


def test_quantile_linear_equals_numpys_bit_for_bit(rng):
    for n in (1, 2, 3, 10, 266, 1001):
        v = rng.uniform(0, 40, n) * rng.choice([1.0, 1e-3, 1e5], n)
        for q in (0.0, 0.1, 0.25, 0.5, 0.55, 0.9, 0.999, 1.0, rng.uniform()):
            assert KK.quantile_linear(v, q) == np.quantile(v, q), (n, q)
    v = np.repeat(rng.uniform(0, 5, 7), 3)  # ties
    assert KK.quantile_linear(v, 0.1) == np.quantile(v, 0.1)


@pytest.mark.parametrize("dtype, fill, step", [(np.float32, np.float32(np.nan), 2), (np.float64, np.nan, 3),
                                               (np.bool_, False, 1)])
def test_kept_shifted_equals_gather_then_roll(rng, dtype, fill, step):
    a = (rng.uniform(size=(40, 10 * step)) * 10).astype(dtype)
    for rows in (np.flatnonzero(rng.uniform(size=40) < 0.7), np.zeros(0, np.int64), np.arange(40)):
        want = np.roll(a[rows], -step, axis=1)
        want[:, -step:] = fill
        got = KK.kept_shifted(a, rows, step, fill)
        assert got.dtype == a.dtype
        np.testing.assert_array_equal(got, want)


def test_usable_patch_ratios_equal_the_masked_numpy_ratios(rng):
    import cv2

    a_img = rng.integers(0, 256, (40, 60), dtype=np.uint8)
    a_img[:10] = 255  # saturated and dark parts: unusable patches
    a_img[30:] = 3
    b_img = np.clip(a_img * 1.07, 0, 255).astype(np.uint8)
    pa = rng.uniform(-5, 65, (300, 2))
    pb = pa + rng.normal(0, 1, pa.shape)
    ia, ib = cv2.integral(a_img), cv2.integral(b_img)
    got = KK.usable_patch_ratios(ia, ib, pa, pb, 9, 10.0, 245.0)
    a, b = ref_patch_means(ia, pa, 9), ref_patch_means(ib, pb, 9)
    ok = (a > 10.0) & (b > 10.0) & (a < 245.0) & (b < 245.0)
    assert 0 < ok.sum() < len(ok)
    np.testing.assert_array_equal(got, a[ok] / b[ok])


def test_kernels_reading_flat_offsets_take_views_as_their_copies(rng):
    img = rng.integers(0, 256, (30, 80), dtype=np.uint8)
    disp = rng.uniform(1, 5, (30, 80)).astype(np.float32)
    disp[5:9, 3:30] = np.nan
    view, dview = img[:, 10:50], disp[:, 10:50]
    pts = rng.uniform(-2, 42, (60, 2))
    for f, args in ((KK.structure_tensors, (pts, 4)), (KK.laplacian_block_mean_abs, (4,)), (KK.window_disparity_range, (pts, 3)),
                    (KK.edge_normals, (pts, 4, 0.25, 13))):
        a = view if f in (KK.structure_tensors, KK.laplacian_block_mean_abs) else dview
        got, want = f(a, *args), f(a.copy(), *args)
        for g, w in zip(got if isinstance(got, tuple) else (got,), want if isinstance(want, tuple) else (want,)):
            np.testing.assert_array_equal(g, w)
    assert KK.laplacian_difference_mean_abs(view) == KK.laplacian_difference_mean_abs(view.copy())
