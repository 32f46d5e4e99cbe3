import numpy as np

from casnav.objects._ground_kernels import count_inliers, ground_mask, inlier_normal_equations


def test_count_inliers_equals_numpy(rng):
    x, y = rng.uniform(0, 320, 500), rng.uniform(0, 240, 500)
    d = 0.01 * x + 0.05 * y - 4 + rng.normal(0, 0.3, 500)
    planes = np.array([[0.01, 0.05, -4.0], [0.0, 0.05, -4.0], [0.0, 0.0, 1.0]]) + rng.normal(0, 1e-3, (3, 3))
    for stride in (1, 3):
        counts = np.empty(3, np.int64)
        count_inliers(planes, x, y, d, stride, 0.4, counts)
        ref = [(np.abs(p[0] * x[::stride] + p[1] * y[::stride] + p[2] - d[::stride]) <= 0.4).sum() for p in planes]
        assert counts.tolist() == ref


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
