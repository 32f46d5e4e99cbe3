"""numba kernels of MLESAC (Torr & Zisserman 2000): mixture likelihood with γ by EM, normalised
DLT homography, rigid 3-D fit, stereo reprojection residuals, the hypothesis loops, the
EM-weighted Gauss–Newton refinement of the camera motion, and the per-track judgement against it.

Pure: imports only numpy, numba and math. Random minimal samples are passed in (drawn by the
caller from its own generator), so the kernels are deterministic.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_GAMMA_EPS = 1e-6


# ------------------------------------------------------------------------------ mixture + EM
@njit(nogil=True, cache=True)
def em_gamma(log_in, log_out, n_iter, gamma0):
    """EM for the inlier fraction γ of the mixture γ·p_in + (1-γ)·p_out.

    log_in, log_out: (N,) float64 log densities of each datum under the inlier Gaussian and the
    outlier uniform. Returns (γ, negative log-likelihood at γ).

    Each datum's two densities are taken once, relative to the larger
    (a = p_in / max, b = p_out / max: one is 1, the other exp(-|log_in - log_out|), no overflow),
    so an EM step costs a division per datum: posterior(inlier) = γa / (γa + (1-γ)b).
    """
    n = log_in.shape[0]
    a = np.empty(n)
    b = np.empty(n)
    top = np.empty(n)
    for i in range(n):
        e = log_in[i] - log_out[i]
        r = math.exp(-abs(e))
        a[i] = 1.0 if e >= 0.0 else r
        b[i] = r if e >= 0.0 else 1.0
        top[i] = log_in[i] if e >= 0.0 else log_out[i]
    g = gamma0
    for _ in range(n_iter):
        s = 0.0
        h = 1.0 - g
        for i in range(n):
            s += g * a[i] / (g * a[i] + h * b[i])
        g = s / n
        if g < _GAMMA_EPS:
            g = _GAMMA_EPS
        elif g > 1.0 - _GAMMA_EPS:
            g = 1.0 - _GAMMA_EPS
    nll = 0.0
    h = 1.0 - g
    for i in range(n):  # -log(γ p_in + (1-γ) p_out)
        nll -= top[i] + math.log(g * a[i] + h * b[i])
    return g, nll


@njit(nogil=True, cache=True)
def samples_needed(gamma, sample_size, confidence):
    """Number of minimal samples so that one is all-inlier with probability ``confidence``."""
    p = gamma ** sample_size
    if p >= 1.0 - 1e-12:
        return 1
    if p <= 1e-12:
        return 1 << 30
    return int(math.ceil(math.log(1.0 - confidence) / math.log(1.0 - p)))


# ------------------------------------------------------------------------------ homography
@njit(nogil=True, cache=True)
def normalising_transform(p):
    """(3, 3) similarity moving the centroid of p (N, 2) to 0 and its mean distance to √2."""
    n = p.shape[0]
    mx = 0.0
    my = 0.0
    for i in range(n):
        mx += p[i, 0]
        my += p[i, 1]
    mx /= n
    my /= n
    md = 0.0
    for i in range(n):
        md += math.sqrt((p[i, 0] - mx) ** 2 + (p[i, 1] - my) ** 2)
    md /= n
    s = math.sqrt(2.0) / md if md > 1e-12 else 1.0
    T = np.zeros((3, 3))
    T[0, 0] = s
    T[1, 1] = s
    T[0, 2] = -s * mx
    T[1, 2] = -s * my
    T[2, 2] = 1.0
    return T


@njit(nogil=True, cache=True)
def dlt_homography(src, dst):
    """Normalised DLT: H (3, 3) with dst ~ H src from N >= 4 correspondences (N, 2) float64.

    Rows of A are weighted equally; the solution is the right singular vector of the smallest
    singular value. Returns H scaled so that H[2, 2] = 1 (or all-NaN if degenerate).
    """
    n = src.shape[0]
    Ts = normalising_transform(src)
    Td = normalising_transform(dst)
    A = np.zeros((2 * n, 9))
    for i in range(n):
        x = Ts[0, 0] * src[i, 0] + Ts[0, 2]
        y = Ts[1, 1] * src[i, 1] + Ts[1, 2]
        u = Td[0, 0] * dst[i, 0] + Td[0, 2]
        v = Td[1, 1] * dst[i, 1] + Td[1, 2]
        A[2 * i, 3] = -x
        A[2 * i, 4] = -y
        A[2 * i, 5] = -1.0
        A[2 * i, 6] = v * x
        A[2 * i, 7] = v * y
        A[2 * i, 8] = v
        A[2 * i + 1, 0] = x
        A[2 * i + 1, 1] = y
        A[2 * i + 1, 2] = 1.0
        A[2 * i + 1, 6] = -u * x
        A[2 * i + 1, 7] = -u * y
        A[2 * i + 1, 8] = -u
    if n == 4:  # square up so the SVD yields a full 9x9 V
        B = np.zeros((9, 9))
        B[:8] = A
        A = B
    else:  # A = QR: A and its 9x9 R factor share right singular vectors (numba's SVD is full-size)
        _, A = np.linalg.qr(A)
    _, _, vt = np.linalg.svd(A)
    return _denormalised(vt[8], Ts, Td)


@njit(nogil=True, cache=True)
def _denormalised(h, Ts, Td):
    """H = Td⁻¹ Hn Ts of the normalised solution h (9,), scaled to H[2, 2] = 1 (all-NaN if it
    cannot be)."""
    Hn = np.zeros((3, 3))
    for r in range(3):
        for c in range(3):
            Hn[r, c] = h[3 * r + c]
    # H = Td^-1 Hn Ts  (Td^-1 of a similarity is analytic)
    s = Td[0, 0]
    Tdi = np.zeros((3, 3))
    Tdi[0, 0] = 1.0 / s
    Tdi[1, 1] = 1.0 / s
    Tdi[0, 2] = -Td[0, 2] / s
    Tdi[1, 2] = -Td[1, 2] / s
    Tdi[2, 2] = 1.0
    H = Tdi @ Hn @ Ts
    if abs(H[2, 2]) < 1e-12:
        return np.full((3, 3), np.nan)
    return H / H[2, 2]


@njit(nogil=True, cache=True)
def transfer_error_sq(H, src, dst):
    """(N,) squared distance between dst and H·src, px²; inf where H maps to infinity."""
    n = src.shape[0]
    e = np.empty(n)
    for i in range(n):
        x = src[i, 0]
        y = src[i, 1]
        w = H[2, 0] * x + H[2, 1] * y + H[2, 2]
        if abs(w) < 1e-12:
            e[i] = np.inf
            continue
        u = (H[0, 0] * x + H[0, 1] * y + H[0, 2]) / w
        v = (H[1, 0] * x + H[1, 1] * y + H[1, 2]) / w
        e[i] = (u - dst[i, 0]) ** 2 + (v - dst[i, 1]) ** 2
    return e


@njit(nogil=True, cache=True)
def _dlt_normal_equations(src, dst, keep):
    """``dlt_homography`` of the points where keep (N,) bool, from the 9 × 9 normal matrix AᵀA
    (its eigenvector of the smallest eigenvalue is A's right singular vector of the smallest
    singular value) instead of a QR of A: the same fit, without the (2m × 9) matrix. At least 4
    kept points."""
    m = 0
    for i in range(src.shape[0]):
        if keep[i]:
            m += 1
    a = np.empty((m, 2))
    b = np.empty((m, 2))
    k = 0
    for i in range(src.shape[0]):
        if keep[i]:
            a[k] = src[i]
            b[k] = dst[i]
            k += 1
    Ts = normalising_transform(a)
    Td = normalising_transform(b)
    M = np.zeros((9, 9))
    r1 = np.zeros(9)
    r2 = np.zeros(9)
    for i in range(m):
        x = Ts[0, 0] * a[i, 0] + Ts[0, 2]
        y = Ts[1, 1] * a[i, 1] + Ts[1, 2]
        u = Td[0, 0] * b[i, 0] + Td[0, 2]
        v = Td[1, 1] * b[i, 1] + Td[1, 2]
        r1[3], r1[4], r1[5], r1[6], r1[7], r1[8] = -x, -y, -1.0, v * x, v * y, v
        r2[0], r2[1], r2[2], r2[6], r2[7], r2[8] = x, y, 1.0, -u * x, -u * y, -u
        for r in range(9):
            for c in range(9):
                M[r, c] += r1[r] * r1[c] + r2[r] * r2[c]
    _, vecs = np.linalg.eigh(M)  # eigenvalues ascending
    return _denormalised(np.ascontiguousarray(vecs[:, 0]), Ts, Td)


@njit(nogil=True, cache=True)
def trimmed_homography(src, dst, inlier_px, iterations, spread):
    """H (3, 3) by trimmed least squares over (N, 2) float64 src, dst: the normalised DLT of all
    points, then ``iterations`` - 1 refits on the points whose transfer error is within
    max(inlier_px, spread × the median error of the previous fit's points), px. All-NaN when
    fewer than 4 points are left or a fit is degenerate."""
    n = src.shape[0]
    keep = np.ones(n, np.bool_)
    H = np.full((3, 3), np.nan)
    for _ in range(max(1, iterations)):
        m = 0
        for i in range(n):
            if keep[i]:
                m += 1
        if m < 4:
            return np.full((3, 3), np.nan)
        H = _dlt_normal_equations(src, dst, keep)
        if not np.isfinite(H[0, 0]):
            return H
        e = np.sqrt(transfer_error_sq(H, src, dst))
        kept = np.empty(m)
        k = 0
        for i in range(n):
            if keep[i]:
                kept[k] = e[i]
                k += 1
        limit = max(inlier_px, spread * np.median(kept))
        for i in range(n):
            keep[i] = e[i] <= limit
    return H


@njit(nogil=True, cache=True)
def whiten2(ex, ey, cxx, cxy, cyy):
    """Whitened 2-D residual (w1, w2) = L⁻¹ e with L Lᵀ = C, and log det C."""
    l11 = math.sqrt(cxx)
    l21 = cxy / l11
    l22 = math.sqrt(max(cyy - l21 * l21, 1e-12 * cyy))
    w1 = ex / l11
    w2 = (ey - l21 * w1) / l22
    return w1, w2, 2.0 * math.log(l11 * l22)


@njit(nogil=True, cache=True)
def homography_r2(H, src, dst, cov):
    """Squared Mahalanobis transfer error (N,) and log det of each point's covariance (N,).

    cov: (N, 3) (cxx, cxy, cyy) px² covariance of dst − H·src. inf where H maps to infinity."""
    n = src.shape[0]
    r2 = np.empty(n)
    ld = np.empty(n)
    for i in range(n):
        x = src[i, 0]
        y = src[i, 1]
        w = H[2, 0] * x + H[2, 1] * y + H[2, 2]
        if abs(w) < 1e-12:
            r2[i] = np.inf
            ld[i] = 0.0
            continue
        u = (H[0, 0] * x + H[0, 1] * y + H[0, 2]) / w
        v = (H[1, 0] * x + H[1, 1] * y + H[1, 2]) / w
        w1, w2, l = whiten2(dst[i, 0] - u, dst[i, 1] - v, cov[i, 0], cov[i, 1], cov[i, 2])
        r2[i] = w1 * w1 + w2 * w2
        ld[i] = l
    return r2, ld


@njit(nogil=True, cache=True)
def _distinct(idx):
    k = idx.shape[0]
    for a in range(k):
        for b in range(a + 1, k):
            if idx[a] == idx[b]:
                return False
    return True


@njit(nogil=True, cache=True)
def _sample_nondegenerate_2d(src, idx):
    """False if three of the four sample points in src are (nearly) collinear."""
    for a in range(4):
        for b in range(a + 1, 4):
            for c in range(b + 1, 4):
                pa = src[idx[a]]
                pb = src[idx[b]]
                pc = src[idx[c]]
                area = abs((pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0]))
                if area < 1.0:  # px²: three points within a pixel of a line
                    return False
    return True


@njit(nogil=True, cache=True)
def mlesac_homography(src, dst, cov, log_out, samples, confidence, em_iters, min_samples):
    """MLESAC over homographies dst ~ H src.

    src, dst: (N, 2) float64 px. cov: (N, 3) (cxx, cxy, cyy) px² covariance of an inlier's
    transfer error (Gaussian inliers).
    log_out: log density of the uniform outlier distribution (e.g. -log(image area)).
    samples: (M, 4) int64 random indices into [0, N). Stops after the number of samples needed
    for ``confidence`` given the best γ so far (at least ``min_samples``).
    Returns (H, γ, nll, samples_used); H is NaN if no valid hypothesis.
    """
    n = src.shape[0]
    best_H = np.full((3, 3), np.nan)
    best_nll = np.inf
    best_g = 0.0
    l2pi = math.log(2.0 * math.pi)
    log_in = np.empty(n)
    lo = np.full(n, log_out)
    need = samples.shape[0]
    used = 0
    ms = np.empty((4, 2))
    md = np.empty((4, 2))
    for m in range(samples.shape[0]):
        if used >= need and used >= min_samples:
            break
        used += 1
        idx = samples[m]
        if not _distinct(idx) or not _sample_nondegenerate_2d(src, idx):
            continue
        for k in range(4):
            ms[k] = src[idx[k]]
            md[k] = dst[idx[k]]
        H = dlt_homography(ms, md)
        if not np.isfinite(H[0, 0]):
            continue
        r2, ld = homography_r2(H, src, dst, cov)
        for i in range(n):
            log_in[i] = -l2pi - 0.5 * ld[i] - 0.5 * r2[i]
        g, nll = em_gamma(log_in, lo, em_iters, best_g if best_g > 0.0 else 0.5)
        if nll < best_nll:
            best_nll = nll
            best_g = g
            best_H = H
            k_need = samples_needed(g, 4, confidence)
            need = min(samples.shape[0], k_need)
    return best_H, best_g, best_nll, used


# ------------------------------------------------------------------------------ stereo 6-DOF
@njit(nogil=True, cache=True)
def exp_so3(w0, w1, w2):
    """(3, 3) rotation of the axis-angle vector (w0, w1, w2), rad (Rodrigues:
    I + sin θ K + (1 - cos θ) K², K the cross-product matrix of the unit axis; I + [w]× below
    θ = 1e-12)."""
    th = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    R = np.eye(3)
    if th < 1e-12:
        R[0, 1] = -w2
        R[0, 2] = w1
        R[1, 0] = w2
        R[1, 2] = -w0
        R[2, 0] = -w1
        R[2, 1] = w0
        return R
    k0 = w0 / th
    k1 = w1 / th
    k2 = w2 / th
    s = math.sin(th)
    c = 1.0 - math.cos(th)
    # K² = k kᵀ - I for a unit k
    R[0, 0] = 1.0 + c * (k0 * k0 - 1.0)
    R[1, 1] = 1.0 + c * (k1 * k1 - 1.0)
    R[2, 2] = 1.0 + c * (k2 * k2 - 1.0)
    R[0, 1] = -s * k2 + c * k0 * k1
    R[1, 0] = s * k2 + c * k0 * k1
    R[0, 2] = s * k1 + c * k0 * k2
    R[2, 0] = -s * k1 + c * k0 * k2
    R[1, 2] = -s * k0 + c * k1 * k2
    R[2, 1] = s * k0 + c * k1 * k2
    return R


@njit(nogil=True, cache=True)
def polar_rotation(R, tol, max_steps, near):
    """(3, 3) polar factor of a near-rotation R by Newton–Schulz steps X ← X − X (XᵀX − I)/2,
    and whether it converged: max |XᵀX − I| <= tol within max_steps, starting below ``near``
    (where the iteration converges quadratically), with det X > 0. Not converged: R is returned
    as given and the caller takes another route."""
    X = R.copy()
    E = np.empty((3, 3))
    for _ in range(max_steps + 1):
        err = 0.0
        for i in range(3):
            for j in range(3):
                e = X[0, i] * X[0, j] + X[1, i] * X[1, j] + X[2, i] * X[2, j] - (1.0 if i == j else 0.0)
                E[i, j] = e
                err = max(err, abs(e))
        if err <= tol:
            det = (X[0, 0] * (X[1, 1] * X[2, 2] - X[1, 2] * X[2, 1])
                   - X[0, 1] * (X[1, 0] * X[2, 2] - X[1, 2] * X[2, 0])
                   + X[0, 2] * (X[1, 0] * X[2, 1] - X[1, 1] * X[2, 0]))
            return (X, True) if det > 0.0 else (R.copy(), False)
        if not err < near:
            break
        Y = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                Y[i, j] = X[i, j] - 0.5 * (X[i, 0] * E[0, j] + X[i, 1] * E[1, j] + X[i, 2] * E[2, j])
        X = Y
    return R.copy(), False


@njit(nogil=True, cache=True)
def perturb_motion(R, t, d):
    """Left perturbation of X1 = R X0 + t by d (6,): X1 = exp([d0:3]) (R X0 + t) + d3:6."""
    dR = exp_so3(d[0], d[1], d[2])
    R2 = np.empty((3, 3))
    t2 = np.empty(3)
    for i in range(3):
        for j in range(3):
            R2[i, j] = dR[i, 0] * R[0, j] + dR[i, 1] * R[1, j] + dR[i, 2] * R[2, j]
        t2[i] = dR[i, 0] * t[0] + dR[i, 1] * t[1] + dR[i, 2] * t[2] + d[3 + i]
    return R2, t2


@njit(nogil=True, cache=True)
def _solve_spd6(A, b, x):
    """x = A⁻¹ b for a symmetric positive definite (6, 6) A, by Cholesky (A is overwritten)."""
    for j in range(6):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        d = math.sqrt(s) if s > 0.0 else 1e-300
        A[j, j] = d
        for i in range(j + 1, 6):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(6):  # L y = b
        s = b[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    for i in range(5, -1, -1):  # Lᵀ x = y
        s = x[i]
        for k in range(i + 1, 6):
            s -= A[k, i] * x[k]
        x[i] = s / A[i, i]


@njit(nogil=True, cache=True, inline="always")
def _moved_ray(R, t, x0, y0, d0, f, cx, cy, fB):
    """A point seen at (x0, y0) px with disparity d0 px, moved by X1 = R X0 + t: (z0 m, the
    rotated viewing ray a = R r (ax, ay, az), r = ((x0 - cx)/f, (y0 - cy)/f, 1), and X1 = z0 a + t
    (X, Y, Z) m)."""
    z = fB / d0
    rx = (x0 - cx) / f
    ry = (y0 - cy) / f
    ax = R[0, 0] * rx + R[0, 1] * ry + R[0, 2]
    ay = R[1, 0] * rx + R[1, 1] * ry + R[1, 2]
    az = R[2, 0] * rx + R[2, 1] * ry + R[2, 2]
    return z, ax, ay, az, z * ax + t[0], z * ay + t[1], z * az + t[2]


@njit(nogil=True, cache=True, inline="always")
def _stereo_point_jac(R, t, x0, y0, d0, x1, y1, d1, sd0, sd1, kxx, kxy, kyy, f, cx, cy, fB, J):
    """The whitened components (w1, w2, w3) of ``_stereo_point`` (up to rounding) and, in J
    (3, 6), their exact derivatives with respect to the left perturbation (ω, τ) of the motion,
    X1 = exp([ω]×)(R X0 + t) + τ, at ω = τ = 0: da = ω × a for a = R r (the viewing ray
    rotated), dX1 = ω × X1 + τ, through the projection u = f X/Z + cx, v = f Y/Z + cy,
    d = fB/Z, the propagated depth noise (ju, jv, jd of ``predict_point``) and the whitening
    (``whiten2``'s Cholesky factor, the disparity residual's sigma). A point that ends behind
    the camera has constant residuals (J = 0)."""
    u, v, dp, ju, jv, jd, ok = predict_point(R, t, x0, y0, d0, f, cx, cy, fB)
    if not ok:
        for k in range(3):
            for j in range(6):
                J[k, j] = 0.0
        return 1e3, 1e3, 0.0
    z, ax, ay, az, X, Y, Z = _moved_ray(R, t, x0, y0, d0, f, cx, cy, fB)
    iz = 1.0 / Z
    dzdd = z * z / fB
    s0 = sd0 * sd0
    cxx = kxx + ju * ju * s0
    cxy = kxy + ju * jv * s0
    cyy = kyy + jv * jv * s0
    l11 = math.sqrt(cxx)
    l21 = cxy / l11
    q = cyy - l21 * l21
    floor = not q > 1e-12 * cyy
    l22 = math.sqrt(1e-12 * cyy if floor else q)
    w1 = (x1 - u) / l11
    w2 = ((y1 - v) - l21 * w1) / l22
    has_d = d1 == d1
    sd2 = sd1 * sd1 + jd * jd * s0
    i3 = 1.0 / math.sqrt(sd2)
    w3 = (d1 - dp) * i3 if has_d else 0.0
    for j in range(6):
        if j < 3:  # rotation: da = e_j × a, dX1 = e_j × X1
            if j == 0:
                dax, day, daz = 0.0, -az, ay
                dX, dY, dZ = 0.0, -Z, Y
            elif j == 1:
                dax, day, daz = az, 0.0, -ax
                dX, dY, dZ = Z, 0.0, -X
            else:
                dax, day, daz = -ay, ax, 0.0
                dX, dY, dZ = -Y, X, 0.0
        else:  # translation: dX1 = e_j
            dax, day, daz = 0.0, 0.0, 0.0
            dX = 1.0 if j == 3 else 0.0
            dY = 1.0 if j == 4 else 0.0
            dZ = 1.0 if j == 5 else 0.0
        du = f * (dX - X * iz * dZ) * iz
        dv = f * (dY - Y * iz * dZ) * iz
        ddp = -fB * iz * iz * dZ
        # ju = f dzdd (ax / Z - X az / Z²), and alike
        dju = f * dzdd * ((dax - ax * iz * dZ) * iz - ((dX * az + X * daz) - 2.0 * X * az * iz * dZ) * iz * iz)
        djv = f * dzdd * ((day - ay * iz * dZ) * iz - ((dY * az + Y * daz) - 2.0 * Y * az * iz * dZ) * iz * iz)
        djd = fB * dzdd * (daz - 2.0 * az * iz * dZ) * iz * iz
        dcxx = 2.0 * ju * dju * s0
        dcxy = (dju * jv + ju * djv) * s0
        dcyy = 2.0 * jv * djv * s0
        dl11 = 0.5 * dcxx / l11
        dl21 = (dcxy - l21 * dl11) / l11
        dl22 = 0.5 * (1e-12 * dcyy if floor else dcyy - 2.0 * l21 * dl21) / l22
        g1 = (-du - w1 * dl11) / l11
        J[0, j] = g1
        J[1, j] = (-dv - dl21 * w1 - l21 * g1 - w2 * dl22) / l22
        J[2, j] = (-ddp * i3 - w3 * jd * djd * s0 / sd2) if has_d else 0.0
    return w1, w2, w3


@njit(nogil=True, cache=True)
def gn_motion(R, t, obs0, obs1, sd0, sd1, cov0, cov1, w, f, cx, cy, fB, iters, step):
    """Gauss–Newton on the weighted normalised stereo residuals (see ``stereo_residuals``).

    w: (N,) weights ≥ 0. Exact Jacobian of the whitened residuals (``_stereo_point_jac``);
    a small Levenberg damping keeps minimal (3-point) problems solvable. Stops after ``iters``
    steps or once a step moves less than ``step`` (rad, m). Returns the refined (R, t).
    The normal equations are accumulated point by point (no (3N, 6) Jacobian is formed).
    (Until session 17 the Jacobian was taken by forward differences of ``step``: seven residual
    evaluations per point and step.)
    """
    n = obs0.shape[0]
    A = np.empty((6, 6))
    b = np.empty(6)
    delta = np.empty(6)
    J = np.empty((3, 6))
    c = np.empty(3)
    for _ in range(iters):
        A[:, :] = 0.0
        b[:] = 0.0
        for i in range(n):
            wi = w[i]
            if wi == 0.0:
                continue
            c[0], c[1], c[2] = _stereo_point_jac(
                R, t, obs0[i, 0], obs0[i, 1], obs0[i, 2], obs1[i, 0], obs1[i, 1], obs1[i, 2], sd0[i], sd1[i],
                cov0[i, 0] + cov1[i, 0], cov0[i, 1] + cov1[i, 1], cov0[i, 2] + cov1[i, 2], f, cx, cy, fB, J)
            for k in range(3):
                for j in range(6):
                    b[j] += wi * J[k, j] * c[k]
                    for m in range(j + 1):
                        A[j, m] += wi * J[k, j] * J[k, m]
        tr = 0.0
        for j in range(6):
            tr += A[j, j]
        lam = 1e-6 * tr / 6.0 + 1e-12
        for j in range(6):
            A[j, j] += lam
            for m in range(j + 1, 6):
                A[j, m] = A[m, j]
        _solve_spd6(A, b, delta)
        for j in range(6):
            delta[j] = -delta[j]
        R, t = perturb_motion(R, t, delta)
        mx = 0.0
        for j in range(6):
            if abs(delta[j]) > mx:
                mx = abs(delta[j])
        if mx < step:
            break
    return R, t


@njit(nogil=True, cache=True)
def backproject(obs, f, cx, cy, fB):
    """(N, 3) camera-frame points, metres, from obs (N, 3) = (x px, y px, disparity px)."""
    n = obs.shape[0]
    X = np.empty((n, 3))
    for i in range(n):
        z = fB / obs[i, 2]
        X[i, 0] = (obs[i, 0] - cx) / f * z
        X[i, 1] = (obs[i, 1] - cy) / f * z
        X[i, 2] = z
    return X


@njit(nogil=True, cache=True)
def predict_point(R, t, x0, y0, d0, f, cx, cy, fB):
    """Where a static point seen at (x0, y0) with disparity d0 appears after X1 = R X0 + t.

    Returns (u, v, d, ju, jv, jd, ok): predicted image position and disparity, px, their
    derivatives with respect to d0, and ok = False if the point ends behind the camera."""
    z, ax, ay, az, X, Y, Z = _moved_ray(R, t, x0, y0, d0, f, cx, cy, fB)
    if Z < 1e-3:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False
    dzdd = z * z / fB  # |dZ0/dd0|
    ju = f * (ax * Z - X * az) / (Z * Z) * dzdd
    jv = f * (ay * Z - Y * az) / (Z * Z) * dzdd
    jd = fB / (Z * Z) * az * dzdd
    return f * X / Z + cx, f * Y / Z + cy, fB / Z, ju, jv, jd, True


@njit(nogil=True, cache=True, inline="always")
def _stereo_point(R, t, x0, y0, d0, x1, y1, d1, sd0, sd1, kxx, kxy, kyy, f, cx, cy, fB):
    """One point of ``stereo_residuals``: (w1, w2, w3, log_norm); (kxx, kxy, kyy) = cov0 + cov1.

    The image and disparity residuals are whitened apart, although an error of d0 moves both
    predictions together. Whitening the three jointly (3x3 Cholesky with the cross terms
    j_u·j_d·σ_d0², j_v·j_d·σ_d0²) is the exact likelihood but measured worse end to end (F1
    0.794 / 0.846 -> 0.777 / 0.839 on 320x240 seeds 101+102 / 105+106, 0.889 -> 0.884 at 640x400)."""
    l2pi = 0.5 * math.log(2.0 * math.pi)
    u, v, dp, ju, jv, jd, ok = predict_point(R, t, x0, y0, d0, f, cx, cy, fB)
    if not ok:
        return 1e3, 1e3, 0.0, -2.0 * l2pi
    s0 = sd0 * sd0
    w1, w2, ld = whiten2(x1 - u, y1 - v, kxx + ju * ju * s0, kxy + ju * jv * s0, kyy + jv * jv * s0)
    ln = -2.0 * l2pi - 0.5 * ld
    if d1 == d1:  # not NaN
        sd2 = sd1 ** 2 + (jd * sd0) ** 2
        return w1, w2, (d1 - dp) / math.sqrt(sd2), ln + (-l2pi - 0.5 * math.log(sd2))
    return w1, w2, 0.0, ln


@njit(nogil=True, cache=True, inline="always")
def _contour_point(R, t, x0, y0, d0, x1, y1, d1, sd0, sd1, kxx, kxy, kyy, nx, ny, f, cx, cy, fB):
    """One point of ``contour_residual_sq``: (r², dof); (kxx, kxy, kyy) = cov0 + cov1."""
    u, v, dp, ju, jv, jd, ok = predict_point(R, t, x0, y0, d0, f, cx, cy, fB)
    if not ok:
        return 1e6, 1
    s0 = sd0 * sd0
    var = nx * nx * (kxx + ju * ju * s0) + 2.0 * nx * ny * (kxy + ju * jv * s0) + ny * ny * (kyy + jv * jv * s0)
    e = nx * (x1 - u) + ny * (y1 - v)
    r2 = e * e / var
    if d1 == d1:
        return r2 + (d1 - dp) ** 2 / (sd1 ** 2 + (jd * sd0) ** 2), 2
    return r2, 1


@njit(nogil=True, cache=True)
def stereo_residuals(R, t, obs0, obs1, sd0, sd1, cov0, cov1, f, cx, cy, fB):
    """Normalised residuals of points under the camera motion X1 = R X0 + t.

    obs0, obs1: (N, 3) (x px, y px, disparity px) at the earlier and the current frame.
    sd0, sd1: (N,) disparity 1-sigma, px. cov0, cov1: (N, 3) (cxx, cxy, cyy) px² KLT
    localisation covariance in each frame.
    The earlier point is back-projected with its disparity, moved, and projected: residual =
    measured − predicted in x, y and disparity. The image residual is whitened by its
    covariance cov0 + cov1 + σ_d0²·j·jᵀ (j = d(projection)/d(d0): depth noise σ_Z = Z²σ_d/(fB)
    propagated through the prediction); the disparity residual is divided by
    sqrt(σ_d1² + (∂d_pred/∂d0 · σ_d0)²). NaN disparity at obs1: the disparity component is left
    out (its normalised value is 0 and it adds no log-normaliser term).
    Returns comps (N, 3) normalised components and log_norm (N,) log of the Gaussian's
    normaliser; r² = sum(comps², axis=1). Points that move behind the camera get comps = 1e3.
    """
    n = obs0.shape[0]
    comps = np.empty((n, 3))
    log_norm = np.empty(n)
    for i in range(n):
        comps[i, 0], comps[i, 1], comps[i, 2], log_norm[i] = _stereo_point(
            R, t, obs0[i, 0], obs0[i, 1], obs0[i, 2], obs1[i, 0], obs1[i, 1], obs1[i, 2], sd0[i], sd1[i],
            cov0[i, 0] + cov1[i, 0], cov0[i, 1] + cov1[i, 1], cov0[i, 2] + cov1[i, 2], f, cx, cy, fB)
    return comps, log_norm


@njit(nogil=True, cache=True)
def contour_residual_sq(R, t, obs0, obs1, sd0, sd1, cov0, cov1, normal, f, cx, cy, fB):
    """(N,) squared normalised residual of points on an occluding contour, and (N,) its dof.

    Such a KLT corner is formed by the near surface's outline against whatever lies behind, so
    it moves with the near surface only across the contour: along it, it slides as the
    background shifts. obs0/obs1 carry the near surface's disparity. The image residual is
    taken along the contour normal (N, 2) unit vectors only, divided by its 1-sigma
    sqrt(nᵀ C n) (C as in ``stereo_residuals``); the disparity residual as there (left out if
    obs1's disparity is NaN). Points that end behind the camera get r² = 1e6.
    """
    n = obs0.shape[0]
    r2 = np.empty(n)
    dof = np.empty(n, np.int64)
    for i in range(n):
        r2[i], dof[i] = _contour_point(R, t, obs0[i, 0], obs0[i, 1], obs0[i, 2], obs1[i, 0], obs1[i, 1], obs1[i, 2],
                                       sd0[i], sd1[i], cov0[i, 0] + cov1[i, 0], cov0[i, 1] + cov1[i, 1],
                                       cov0[i, 2] + cov1[i, 2], normal[i, 0], normal[i, 1], f, cx, cy, fB)
    return r2, dof


@njit(nogil=True, cache=True)
def _sample_nondegenerate_3d(X, idx, min_side_m):
    """False if the three sample points are (nearly) collinear or coincident."""
    a = X[idx[0]]
    b = X[idx[1]]
    c = X[idx[2]]
    u = b - a
    v = c - a
    cr = np.array([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]])
    area2 = math.sqrt(cr[0] ** 2 + cr[1] ** 2 + cr[2] ** 2)
    return area2 > min_side_m * min_side_m


@njit(nogil=True, cache=True)
def mlesac_rigid(obs0, obs1, sd0, sd1, cov0, cov1, f, cx, cy, fB, log_out, samples, confidence,
                 em_iters, min_samples, min_side_m, R0, t0, gn_iters, gn_step):
    """MLESAC over camera motions (R, t), X1 = R X0 + t.

    Minimal sample: 3 points; the motion that best explains their (x, y, d) in the current frame
    from their back-projection in the earlier frame, by ``gn_iters`` Gauss–Newton steps from the
    prior (R0, t0) (a 3-D→2-D+disparity solve; far points' noisy depth is down-weighted by
    their sigma instead of corrupting a 3-D→3-D fit). Each hypothesis
    is scored by the mixture likelihood of the normalised stereo residuals (``stereo_residuals``)
    with γ by EM. obs1 must have finite disparity for all points (used by the minimal solver).
    cov0, cov1: (N, 3) KLT localisation covariances, px² (see ``stereo_residuals``).
    log_out: (N,) log density of the uniform outlier distribution of each point.
    samples: (M, 3) int64 random indices. Returns (R, t, γ, nll, samples_used); R is NaN if none.
    """
    X0 = backproject(obs0, f, cx, cy, fB)
    n = obs0.shape[0]
    best_R = np.full((3, 3), np.nan)
    best_t = np.full(3, np.nan)
    best_nll = np.inf
    best_g = 0.0
    log_in = np.empty(n)
    need = samples.shape[0]
    used = 0
    a0 = np.empty((3, 3))
    a1 = np.empty((3, 3))
    s0 = np.empty(3)
    s1 = np.empty(3)
    c0 = np.empty((3, 3))
    c1 = np.empty((3, 3))
    w1 = np.ones(3)
    for m in range(samples.shape[0]):
        if used >= need and used >= min_samples:
            break
        used += 1
        idx = samples[m]
        if not _distinct(idx) or not _sample_nondegenerate_3d(X0, idx, min_side_m):
            continue
        for k in range(3):
            a0[k] = obs0[idx[k]]
            a1[k] = obs1[idx[k]]
            s0[k] = sd0[idx[k]]
            s1[k] = sd1[idx[k]]
            c0[k] = cov0[idx[k]]
            c1[k] = cov1[idx[k]]
        R, t = gn_motion(R0, t0, a0, a1, s0, s1, c0, c1, w1, f, cx, cy, fB, gn_iters, gn_step)
        comps, log_norm = stereo_residuals(R, t, obs0, obs1, sd0, sd1, cov0, cov1, f, cx, cy, fB)
        for i in range(n):
            log_in[i] = log_norm[i] - 0.5 * (comps[i, 0] ** 2 + comps[i, 1] ** 2 + comps[i, 2] ** 2)
        g, nll = em_gamma(log_in, log_out, em_iters, best_g if best_g > 0.0 else 0.5)
        if nll < best_nll:
            best_nll = nll
            best_g = g
            best_R = R
            best_t = t
            need = min(samples.shape[0], samples_needed(g, 3, confidence))
    return best_R, best_t, best_g, best_nll, used


@njit(nogil=True, cache=True)
def inlier_posterior(log_in, log_out, gamma):
    """(N,) posterior γ·p_in / (γ·p_in + (1-γ)·p_out), in the log domain (γ clipped to
    [1e-6, 1 - 1e-6], the log ratio to ±50)."""
    g = min(max(gamma, _GAMMA_EPS), 1.0 - _GAMMA_EPS)
    lg1 = math.log1p(-g)
    lg = math.log(g)
    n = log_in.shape[0]
    out = np.empty(n)
    for i in range(n):
        d = (lg1 + log_out[i]) - (lg + log_in[i])
        out[i] = 1.0 / (1.0 + math.exp(min(max(d, -50.0), 50.0)))
    return out


@njit(nogil=True, cache=True)
def score_rigid(R, t, obs0, obs1, sd0, sd1, cov0, cov1, f, cx, cy, fB, log_out, em_iters):
    """Mixture score of the camera motion (R, t) over all points: (r2 (N,) squared normalised
    residual, log_in (N,) log inlier density, γ by EM, negative log-likelihood)."""
    comps, log_norm = stereo_residuals(R, t, obs0, obs1, sd0, sd1, cov0, cov1, f, cx, cy, fB)
    n = obs0.shape[0]
    r2 = np.empty(n)
    log_in = np.empty(n)
    for i in range(n):
        r2[i] = comps[i, 0] * comps[i, 0] + comps[i, 1] * comps[i, 1] + comps[i, 2] * comps[i, 2]
        log_in[i] = log_norm[i] - 0.5 * r2[i]
    g, nll = em_gamma(log_in, log_out, em_iters, 0.5)
    return r2, log_in, g, nll


@njit(nogil=True, cache=True)
def refine_rigid(R, t, obs0, obs1, sd0, sd1, cov0, cov1, f, cx, cy, fB, log_out, em_iters, refine_iters,
                 gn_step, min_improvement):
    """EM-weighted Gauss–Newton of (R, t) on all points: each pass weights the points by their
    inlier posterior, takes one Gauss–Newton step and keeps it only if the mixture likelihood
    improves; stops after ``refine_iters`` passes, at the first pass that does not improve, or
    after one that improves the negative log-likelihood by less than ``min_improvement``.
    Returns (R, t, r2, log_in, γ, nll) of the kept motion (see ``score_rigid``)."""
    r2, log_in, g, nll = score_rigid(R, t, obs0, obs1, sd0, sd1, cov0, cov1, f, cx, cy, fB, log_out, em_iters)
    for _ in range(refine_iters):
        w = inlier_posterior(log_in, log_out, g)
        R2, t2 = gn_motion(R, t, obs0, obs1, sd0, sd1, cov0, cov1, w, f, cx, cy, fB, 1, gn_step)
        r2b, lib, gb, nllb = score_rigid(R2, t2, obs0, obs1, sd0, sd1, cov0, cov1, f, cx, cy, fB, log_out, em_iters)
        if not nllb < nll:
            break
        improved = nll - nllb
        R, t, r2, log_in, g, nll = R2, t2, r2b, lib, gb, nllb
        if improved < min_improvement:
            break
    return R, t, r2, log_in, g, nll


@njit(nogil=True, cache=True)
def refit_selection(c, xy, disp, on_edge, background, max_points):
    """(rows, n): (K,) int64 rows of the tracks a refit from window column ``c`` to the last one
    uses: seen in both (finite position then, finite disparity then and now), on a depth edge in
    neither, and ``background`` (N,) bool; of more than ``max_points``, ``max_points`` evenly
    spread over the track list (ids: oldest first), as ``idx[np.linspace(0, n - 1,
    max_points).astype(np.int64)]`` picks them; n: how many qualified. xy: (N, W, 2), disp:
    (N, W), on_edge: (N, W) window arrays."""
    n = disp.shape[0]
    last = disp.shape[1] - 1
    idx = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        if (np.isfinite(disp[i, c]) and np.isfinite(disp[i, last]) and np.isfinite(xy[i, c, 0])
                and not on_edge[i, c] and not on_edge[i, last] and background[i]):
            idx[m] = i
            m += 1
    if m <= max_points:
        return idx[:m].copy(), m
    step = (m - 1) / (max_points - 1)  # numpy's linspace: i * step, the last one exactly the end
    out = np.empty(max_points, np.int64)
    for k in range(max_points - 1):
        out[k] = idx[int(k * step)]
    out[max_points - 1] = idx[m - 1]
    return out, m


@njit(nogil=True, cache=True)
def refit_from_column(R, t, c, xy, disp, sigma_d, cov, rows, f, cx, cy, fB, log_out_value, em_iters,
                      refine_iters, gn_step, min_improvement):
    """``refine_rigid`` of the motion from window column ``c`` to the last one, from the guess
    (R, t), on the tracks ``rows`` (``refit_selection``): their (x, y, d) and sigmas gathered from
    the window arrays xy (N, W, 2), disp, sigma_d (N, W) px, cov (N, W, 3) px², every point's
    outlier log density ``log_out_value`` (all have both disparities). Returns (R, t)."""
    k = rows.shape[0]
    last = disp.shape[1] - 1
    obs0 = np.empty((k, 3))
    obs1 = np.empty((k, 3))
    sd0 = np.empty(k)
    sd1 = np.empty(k)
    cov0 = np.empty((k, 3))
    cov1 = np.empty((k, 3))
    for j in range(k):
        i = rows[j]
        obs0[j, 0], obs0[j, 1], obs0[j, 2] = xy[i, c, 0], xy[i, c, 1], disp[i, c]
        obs1[j, 0], obs1[j, 1], obs1[j, 2] = xy[i, last, 0], xy[i, last, 1], disp[i, last]
        sd0[j], sd1[j] = sigma_d[i, c], sigma_d[i, last]
        for q in range(3):
            cov0[j, q] = cov[i, c, q]
            cov1[j, q] = cov[i, last, q]
    log_out = np.full(k, log_out_value)
    R2, t2, _, _, _, _ = refine_rigid(R, t, obs0, obs1, sd0, sd1, cov0, cov1, f, cx, cy, fB, log_out, em_iters,
                                      refine_iters, gn_step, min_improvement)
    return R2, t2


@njit(nogil=True, cache=True)
def judge_tracks(T, ref, xy, disp, sigma_d, cov, on_edge, edge_normal, near_disp, spread, far_disp, contour,
                 contour_disparity, interval_steps, sigma_default, f, cx, cy, fB):
    """Squared normalised residual of every track against the camera motion from its reference
    window column to the current (last) one.

    T: (W, 4, 4) transforms X_cur = T[c] X_c. ref: (N,) int64 reference column, -1 = not judged.
    xy: (N, W, 2) px; disp, sigma_d, near_disp, far_disp: (N, W) px; cov: (N, W, 3) px²;
    on_edge: (N, W) bool; edge_normal: (N, W, 2); spread: (N,) near-side disparity spread px
    (used when it has N entries, else ignored).
    A track on a depth edge at its reference or now is judged by ``contour_residual_sq`` when
    ``contour`` (near-side disparity, normal of the current frame or else the reference's; the
    current disparity only with ``contour_disparity``; disparity sigma max(sigma_default,
    spread)), NaN otherwise; other tracks by ``stereo_residuals``. A contour track on an edge at
    its reference whose far_disp there is finite and below the near side's (a thin near
    structure) keeps the smallest r² over ``interval_steps`` (>= 2; fewer = off) reference
    disparities evenly from far_disp to the near side's, both included.
    Returns r2 (N,) float64 (NaN = not judged) and dof (N,) int64.
    """
    n = ref.shape[0]
    last = xy.shape[1] - 1
    r2 = np.full(n, np.nan)
    dof = np.full(n, 3, np.int64)
    use_spread = spread.shape[0] == n
    for i in range(n):
        c = ref[i]
        if c < 0:
            continue
        R = T[c, :3, :3]
        t = T[c, :3, 3]
        kxx = cov[i, c, 0] + cov[i, last, 0]
        kxy = cov[i, c, 1] + cov[i, last, 1]
        kyy = cov[i, c, 2] + cov[i, last, 2]
        if not (on_edge[i, c] or on_edge[i, last]):
            w1, w2, w3, _ = _stereo_point(R, t, xy[i, c, 0], xy[i, c, 1], disp[i, c], xy[i, last, 0], xy[i, last, 1],
                                          disp[i, last], sigma_d[i, c], sigma_d[i, last], kxx, kxy, kyy, f, cx, cy, fB)
            r2[i] = w1 * w1 + w2 * w2 + w3 * w3
            dof[i] = 3 if disp[i, last] == disp[i, last] else 2
            continue
        if not contour:
            continue
        dof[i] = 2
        nx = edge_normal[i, last, 0]
        ny = edge_normal[i, last, 1]
        if not nx == nx:
            nx = edge_normal[i, c, 0]
            ny = edge_normal[i, c, 1]
        d0 = near_disp[i, c] if on_edge[i, c] else disp[i, c]
        d1 = np.nan
        if contour_disparity:
            d1 = near_disp[i, last] if on_edge[i, last] else disp[i, last]
        if not (nx == nx and d0 == d0):
            continue
        sd = sigma_default
        if use_spread and spread[i] > sd:
            sd = spread[i]
        r2[i], dof[i] = _contour_point(R, t, xy[i, c, 0], xy[i, c, 1], d0, xy[i, last, 0], xy[i, last, 1], d1,
                                       sd, sd, kxx, kxy, kyy, nx, ny, f, cx, cy, fB)
        dfar = far_disp[i, c]
        if interval_steps >= 2 and on_edge[i, c] and dfar < d0:
            for k in range(interval_steps - 1):
                dk = dfar + (d0 - dfar) * (k / (interval_steps - 1))
                rk, dk_dof = _contour_point(R, t, xy[i, c, 0], xy[i, c, 1], dk, xy[i, last, 0], xy[i, last, 1], d1,
                                            sd, sd, kxx, kxy, kyy, nx, ny, f, cx, cy, fB)
                if rk / dk_dof < r2[i] / dof[i]:
                    r2[i], dof[i] = rk, dk_dof
    return r2, dof
