"""numba kernels of the ground plane in disparity space, d = a·x + b·y + c (``objects.ground``).
Pure: imports only numpy and numba."""

import numpy as np
from numba import njit


@njit(nogil=True, cache=True)
def inlier_normal_equations(a, b, c, x, y, d, tol_px, ata, atb):
    """Least-squares normal equations of the plane through the samples within tol_px of the plane
    (a, b, c): ata (3, 3) = Σ u uᵀ, atb (3,) = Σ u·d with u = (x, y, 1), float64 out; returns
    their number."""
    for r in range(3):
        atb[r] = 0.0
        for s in range(3):
            ata[r, s] = 0.0
    m = 0
    for i in range(d.shape[0]):
        if abs(a * x[i] + b * y[i] + c - d[i]) > tol_px:
            continue
        u0, u1 = x[i], y[i]
        ata[0, 0] += u0 * u0
        ata[0, 1] += u0 * u1
        ata[0, 2] += u0
        ata[1, 1] += u1 * u1
        ata[1, 2] += u1
        ata[2, 2] += 1.0
        atb[0] += u0 * d[i]
        atb[1] += u1 * d[i]
        atb[2] += d[i]
        m += 1
    ata[1, 0] = ata[0, 1]
    ata[2, 0] = ata[0, 2]
    ata[2, 1] = ata[1, 2]
    return m


@njit(nogil=True, cache=True)
def ground_mask(disparity_px, a, b, c, height_m, sigma_px, tol_m, x0, y0, x1, y1, out):
    """out[y − y0, x − x0] = pixel (x, y) of the window lies within tol_m of the plane along its
    ray: the plane's disparity g = a·x + b·y + c > 0, the pixel's disparity d is finite and
    |h·(d − g)/d| ≤ tol_m, and that height is known to within tol_m (h·sigma_px/d ≤ tol_m).
    disparity_px: (H, W) float32; out: (y1 − y0, x1 − x0) bool."""
    for yy in range(y0, y1):
        row = disparity_px[yy]
        for xx in range(x0, x1):
            g = a * xx + b * yy + c
            dv = row[xx]
            ok = False
            if g > 0 and dv > 0 and height_m * sigma_px <= tol_m * dv:
                ok = abs(height_m * (dv - g)) <= tol_m * dv
            out[yy - y0, xx - x0] = ok


@njit(nogil=True, cache=True)
def best_plane(x, y, d, tri, f_px, cx, cy, baseline_m, min_height_m, max_height_m, min_cos_down,
               stride, tol_px, plane):
    """RANSAC scoring of 3-point planes d = a·x + b·y + c through the samples tri[k] (K, 3) int64
    of (x, y, d) (N,) float64: a plane qualifies when the camera lies min_height_m..max_height_m
    from it and the cosine between its normal and the image's down axis is at least
    min_cos_down; its score is the number of samples i = 0, stride, 2·stride, … within tol_px.
    plane: (3,) float64 out, the best qualifying plane (the first of equal scores); returns its
    score, −1 when none qualifies (degenerate samples never do)."""
    # the scored subset, contiguous: the count below then runs without a branch per sample
    n_s = (d.shape[0] + stride - 1) // stride
    xs, ys, ds = np.empty(n_s), np.empty(n_s), np.empty(n_s)
    for s in range(n_s):
        xs[s], ys[s], ds[s] = x[s * stride], y[s * stride], d[s * stride]
    best = -1
    for k in range(tri.shape[0]):
        i, j, m = tri[k, 0], tri[k, 1], tri[k, 2]
        # Cramer's rule on [[x, y, 1]] (a, b, c) = d for the three samples
        det = (x[i] * (y[j] - y[m]) - y[i] * (x[j] - x[m]) + (x[j] * y[m] - x[m] * y[j]))
        if abs(det) < 1e-9:
            continue
        a = (d[i] * (y[j] - y[m]) - y[i] * (d[j] - d[m]) + (d[j] * y[m] - d[m] * y[j])) / det
        b = (x[i] * (d[j] - d[m]) - d[i] * (x[j] - x[m]) + (x[j] * d[m] - x[m] * d[j])) / det
        c = (x[i] * (y[j] * d[m] - y[m] * d[j]) - y[i] * (x[j] * d[m] - x[m] * d[j])
             + d[i] * (x[j] * y[m] - x[m] * y[j])) / det
        cz = (c + a * cx + b * cy) / f_px
        q = (a * a + b * b + cz * cz) ** 0.5  # = B / height
        if not q > 0:
            continue
        h = baseline_m / q
        if h < min_height_m or h > max_height_m or b / q < min_cos_down:
            continue
        n_in = 0
        for s in range(n_s):
            n_in += abs(a * xs[s] + b * ys[s] + c - ds[s]) <= tol_px
        if n_in > best:
            best = n_in
            plane[0] = a
            plane[1] = b
            plane[2] = c
    return best


@njit(nogil=True, cache=True)
def grid_samples(disparity_px, grid_px, min_disparity_px, x, y, d):
    """The plane's samples: every grid_px-th pixel (x, y multiples of grid_px) whose disparity is
    finite and >= min_disparity_px (a float32, compared in float32), in row-major order (as
    np.nonzero lists them). disparity_px: (H, W) float32. x, y, d: (≥ ceil(H/g)·ceil(W/g),)
    float64 out: the samples' px coordinates and disparities. Returns their number."""
    h, w = disparity_px.shape
    n = 0
    for yy in range(0, h, grid_px):
        row = disparity_px[yy]
        for xx in range(0, w, grid_px):
            v = row[xx]
            if np.isfinite(v) and v >= min_disparity_px:
                x[n] = xx
                y[n] = yy
                d[n] = v
                n += 1
    return n
