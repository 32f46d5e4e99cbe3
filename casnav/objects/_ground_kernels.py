"""numba kernels of the ground plane in disparity space, d = a·x + b·y + c (``objects.ground``).
Pure: imports only numba."""

from numba import njit


@njit(nogil=True, cache=True)
def count_inliers(planes, x, y, d, stride, tol_px, counts):
    """counts[k] = number of samples i = 0, stride, 2·stride, … with
    |planes[k, 0]·x[i] + planes[k, 1]·y[i] + planes[k, 2] − d[i]| ≤ tol_px.
    planes: (K, 3) float64; x, y, d: (N,) float64 px; counts: (K,) int64 out."""
    n = d.shape[0]
    for k in range(planes.shape[0]):
        a, b, c = planes[k, 0], planes[k, 1], planes[k, 2]
        m = 0
        for i in range(0, n, stride):
            if abs(a * x[i] + b * y[i] + c - d[i]) <= tol_px:
                m += 1
        counts[k] = m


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
