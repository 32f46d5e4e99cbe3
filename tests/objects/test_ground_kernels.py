import numpy as np

from casnav.objects._ground_kernels import best_plane, grid_samples, ground_mask, inlier_normal_equations
from casnav.objects.ground import plane_height_m


def test_inlier_normal_equations_equal_least_squares(rng):
    x, y = rng.uniform(0, 320, 400), rng.uniform(0, 240, 400)
    d = 0.02 * x + 0.04 * y - 3 + rng.normal(0, 0.1, 400)
    d[:50] += 5.0  # outliers
    ata, atb = np.empty((3, 3)), np.empty(3)
    m = inlier_normal_equations(0.02, 0.04, -3.0, x, y, d, 0.4, ata, atb)
    inl = np.abs(0.02 * x + 0.04 * y - 3 - d) <= 0.4
    A = np.column_stack((x, y, np.ones(400)))[inl]
    assert m == inl.sum()
    np.testing.assert_allclose(ata, A.T @ A, rtol=1e-12)
    np.testing.assert_allclose(atb, A.T @ d[inl], rtol=1e-12)
    np.testing.assert_allclose(np.linalg.solve(ata, atb), np.linalg.lstsq(A, d[inl], rcond=None)[0], rtol=1e-9)


def test_ground_mask_equals_the_height_test(rng):
    h_px, w_px = 60, 80
    a, b, c, height, sigma, tol = 0.003, 0.05, 0.5, 1.5, 0.2, 0.15  # g = 1.8..3.5 px in the window
    yy, xx = np.mgrid[0:h_px, 0:w_px]
    disp = rng.uniform(-1, 8, (h_px, w_px))
    near = rng.random(disp.shape) < 0.5  # half the pixels near the plane
    disp[near] = (a * xx + b * yy + c + rng.normal(0, 0.1, disp.shape))[near]
    disp = disp.astype(np.float32)
    disp[rng.random(disp.shape) < 0.1] = np.nan
    out = np.empty((30, 50), bool)
    ground_mask(disp, a, b, c, height, sigma, tol, 20, 25, 70, 55, out)
    ref = np.zeros((30, 50), bool)
    for yy in range(25, 55):
        for xx in range(20, 70):
            g, dv = a * xx + b * yy + c, float(disp[yy, xx])
            ref[yy - 25, xx - 20] = bool(g > 0 and dv > 0 and height * sigma / dv <= tol
                                         and abs(height * (dv - g) / dv) <= tol)
    assert np.array_equal(out, ref)
    assert 0 < ref.sum() < ref.size


def test_best_plane_equals_solving_each_sample_with_numpy(rng):
    f, cx, cy, b_m = 220.0, 160.0, 120.0, 0.075
    n = 600
    x, y = rng.uniform(0, 320, n).round(), rng.uniform(0, 240, n).round()
    ground = rng.random(n) < 0.6          # a ground plane (camera 1.5 m up) and clutter
    d = np.where(ground, (b_m / 1.5) * (y - cy) + 0.002 * (x - cx), rng.uniform(0.5, 8, n))
    d = d + rng.normal(0, 0.05, n)
    tri = rng.integers(0, n, size=(80, 3))
    tri[5] = [3, 3, 7]                    # a degenerate sample
    cos_min, stride, tol = np.cos(np.radians(35)), 2, 0.3
    plane = np.empty(3)
    got = best_plane(x, y, d, tri, f, cx, cy, b_m, 0.8, 2.5, cos_min, stride, tol, plane)
    best, ref = -1, None
    for t in tri:
        M = np.column_stack((x[t], y[t], np.ones(3)))
        if abs(np.linalg.det(M)) < 1e-9:
            continue
        abc = np.linalg.solve(M, d[t])
        h, cos_down = plane_heights_m(abc[None], f, cx, cy, b_m)
        if not (0.8 <= h[0] <= 2.5 and cos_down[0] >= cos_min):
            continue
        cnt = int((np.abs(abc[0] * x[::stride] + abc[1] * y[::stride] + abc[2] - d[::stride]) <= tol).sum())
        if cnt > best:
            best, ref = cnt, abc
    assert got == best and best > 0.5 * len(range(0, n, stride)) * 0.6
    np.testing.assert_allclose(plane, ref, rtol=1e-6, atol=1e-9)
    none = np.empty(3)
    assert best_plane(x, y, np.full(n, 5.0), tri, f, cx, cy, b_m, 0.8, 2.5, cos_min, stride, tol, none) == -1


def test_grid_samples_equal_the_strided_nonzero(rng):
    for h_px, w_px, g in ((60, 80, 4), (61, 83, 4), (30, 40, 1), (37, 29, 5)):
        disp = rng.uniform(-1, 6, (h_px, w_px)).astype(np.float32)
        disp[rng.random(disp.shape) < 0.1] = np.nan
        disp[rng.random(disp.shape) < 0.05] = np.inf
        disp[0, 0] = np.float32(1.0)  # at the threshold: kept
        size = -(-h_px // g) * -(-w_px // g)
        x, y, d = np.empty(size), np.empty(size), np.empty(size)
        n = grid_samples(disp, g, np.float32(1.0), x, y, d)
        sub = disp[::g, ::g]
        ys, xs = np.nonzero(np.isfinite(sub) & (sub >= 1.0))
        assert n == len(xs)
        assert np.array_equal(x[:n], xs.astype(np.float64) * g)
        assert np.array_equal(y[:n], ys.astype(np.float64) * g)
        assert np.array_equal(d[:n], sub[ys, xs].astype(np.float64))


def plane_heights_m(planes, f_px, cx, cy, baseline_m):
    """Slow, obvious: ``plane_height_m`` of (K, 3) planes in numpy, ((K,), (K,))."""
    planes = np.asarray(planes, np.float64).reshape(-1, 3)
    a, b, c = planes[:, 0], planes[:, 1], planes[:, 2]
    cz = (c + a * cx + b * cy) / f_px
    k = np.sqrt(a * a + b * b + cz * cz)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (np.where(k > 0, baseline_m / k, np.inf), np.where(k > 0, b / k, 0.0))


def test_one_plane_height_equals_plane_heights(rng):
    f, cx, cy, b_m = 300.0, 160.5, 119.5, 0.12
    planes = np.vstack([rng.normal(0, 0.05, (20, 3)) + [0.0, 0.08, -8.0], np.zeros((1, 3))])
    hs, coss = plane_heights_m(planes, f, cx, cy, b_m)
    for plane, h, cos_down in zip(planes, hs, coss):
        assert plane_height_m(plane, f, cx, cy, b_m) == (h, cos_down)  # bit for bit
