"""numba kernels of MLESAC against slow, obvious references."""

from __future__ import annotations

import math

import numpy as np

from casnav.motion import _mlesac_kernels as K
from tests.motion.synth import GEOM, project, rotation


def ref_em(log_in, log_out, n_iter, g):
    for _ in range(n_iter):
        a = g * np.exp(log_in)
        b = (1 - g) * np.exp(log_out)
        g = float(np.clip(np.mean(a / (a + b)), 1e-6, 1 - 1e-6))
    return g, float(-np.sum(np.log(g * np.exp(log_in) + (1 - g) * np.exp(log_out))))


def ref_dlt(src, dst):
    def T(p):
        m = p.mean(0)
        s = math.sqrt(2) / np.mean(np.linalg.norm(p - m, axis=1))
        return np.array([[s, 0, -s * m[0]], [0, s, -s * m[1]], [0, 0, 1]])
    Ts, Td = T(src), T(dst)
    a = (np.c_[src, np.ones(len(src))] @ Ts.T)[:, :2]
    b = (np.c_[dst, np.ones(len(dst))] @ Td.T)[:, :2]
    rows = []
    for (x, y), (u, v) in zip(a, b):
        rows.append([0, 0, 0, -x, -y, -1, v * x, v * y, v])
        rows.append([x, y, 1, 0, 0, 0, -u * x, -u * y, -u])
    _, _, vt = np.linalg.svd(np.array(rows))
    H = np.linalg.inv(Td) @ vt[-1].reshape(3, 3) @ Ts
    return H / H[2, 2]


def ref_stereo_residual(R, t, o0, o1, sd0, sd1, g, s):
    """One point at a time, with the Jacobian of the prediction w.r.t. d0 by finite differences."""
    out = []
    for a, b, s0, s1 in zip(o0, o1, sd0, sd1):
        def pred(d0):
            z = g.fB / d0
            X = np.array([(a[0] - g.cx) / g.f_px * z, (a[1] - g.cy) / g.f_px * z, z])
            Y = R @ X + t
            return np.array([g.f_px * Y[0] / Y[2] + g.cx, g.f_px * Y[1] / Y[2] + g.cy, g.fB / Y[2]])
        p = pred(a[2])
        h = 1e-6
        j = (pred(a[2] + h) - pred(a[2] - h)) / (2 * h)
        C = 2 * s * s * np.eye(2) + s0 ** 2 * np.outer(j[:2], j[:2])  # image residual covariance
        img = np.linalg.solve(np.linalg.cholesky(C), (b - p)[:2])   # whitened
        out.append([img[0], img[1], (b - p)[2] / np.sqrt(s1 ** 2 + (j[2] * s0) ** 2)])
    return np.array(out)


def test_em_gamma_matches_reference(rng):
    log_in = rng.normal(-3, 2, 300)
    log_out = np.full(300, -10.0)
    g, nll = K.em_gamma(log_in, log_out, 8, 0.5)
    gr, nllr = ref_em(log_in, log_out, 8, 0.5)
    assert abs(g - gr) < 1e-9 and abs(nll - nllr) < 1e-6 * abs(nllr)


def test_samples_needed_formula():
    for g, s in [(0.5, 4), (0.8, 3), (0.3, 4)]:
        want = math.ceil(math.log(0.05) / math.log(1 - g ** s))
        assert K.samples_needed(g, s, 0.95) == want


def test_dlt_matches_reference(rng):
    src = rng.uniform(0, 320, (30, 2))
    dst = src * 1.1 + rng.normal(0, 2, (30, 2)) + 5
    np.testing.assert_allclose(K.dlt_homography(src, dst), ref_dlt(src, dst), atol=1e-8)
    # four points: exact
    H = np.array([[1.05, 0.02, 4.0], [-0.03, 0.97, -6.0], [2e-4, -1e-4, 1.0]])
    s4 = np.array([[10.0, 10], [300, 20], [280, 230], [20, 200]])
    p = np.c_[s4, np.ones(4)] @ H.T
    np.testing.assert_allclose(K.dlt_homography(s4, p[:, :2] / p[:, 2:]), H, atol=1e-8)


def test_transfer_error_matches_reference(rng):
    H = np.array([[1.0, 0.01, 3.0], [0.0, 1.02, -1.0], [1e-4, 0.0, 1.0]])
    src = rng.uniform(0, 320, (50, 2))
    dst = rng.uniform(0, 320, (50, 2))
    p = np.c_[src, np.ones(50)] @ H.T
    want = np.sum((p[:, :2] / p[:, 2:] - dst) ** 2, axis=1)
    np.testing.assert_allclose(K.transfer_error_sq(H, src, dst), want, rtol=1e-12)


def test_exp_so3_matches_rodrigues():
    from tests.motion.synth import rotation as rod
    for w in [(0.1, -0.2, 0.3), (1e-14, 0, 0), (0.0, 2.5, 0.0)]:
        np.testing.assert_allclose(K.exp_so3(*w), rod(*w), atol=1e-12)


def test_stereo_residuals_match_reference(rng):
    R = rotation(0.01, -0.04, 0.02)
    t = np.array([0.05, -0.02, -0.3])
    X = np.c_[rng.uniform(-3, 3, 40), rng.uniform(-1, 1.5, 40), rng.uniform(2, 20, 40)]
    o0 = project(X)
    o1 = project(X @ R.T + t) + rng.normal(0, 0.5, (40, 3))
    sd0 = rng.uniform(0.2, 0.5, 40)
    sd1 = rng.uniform(0.2, 0.5, 40)
    cov = np.tile([0.25, 0.0, 0.25], (40, 1))
    comps, log_norm = K.stereo_residuals(R, t, o0, o1, sd0, sd1, cov, cov, GEOM.f_px, GEOM.cx, GEOM.cy, GEOM.fB)
    want = ref_stereo_residual(R, t, o0, o1, sd0, sd1, GEOM, 0.5)
    np.testing.assert_allclose(comps, want, rtol=1e-5, atol=1e-7)
    # NaN current disparity: only the image residual counts
    o1n = o1.copy()
    o1n[:5, 2] = np.nan
    c2, ln2 = K.stereo_residuals(R, t, o0, o1n, sd0, sd1, cov, cov, GEOM.f_px, GEOM.cx, GEOM.cy, GEOM.fB)
    assert np.all(c2[:5, 2] == 0) and np.allclose(c2[:5, :2], comps[:5, :2])
    assert np.all(ln2[:5] > log_norm[:5])  # one Gaussian factor fewer


def ref_mlesac_homography(src, dst, sigma, log_out, samples, conf, em_iters, min_samples):
    """The MLESAC loop in plain Python, using the (reference-checked) DLT and EM."""
    best = (None, np.inf, 0.0)
    need, used = len(samples), 0
    for idx in samples:
        if used >= need and used >= min_samples:
            break
        used += 1
        if len(set(idx.tolist())) < 4:
            continue
        pts = src[idx]
        def area(a, b, c):
            u, v = pts[b] - pts[a], pts[c] - pts[a]
            return abs(u[0] * v[1] - u[1] * v[0])
        if any(area(a, b, c) < 1.0
               for a in range(4) for b in range(a + 1, 4) for c in range(b + 1, 4)):
            continue
        H = ref_dlt(pts, dst[idx])
        p = np.c_[src, np.ones(len(src))] @ H.T
        e2 = np.sum((p[:, :2] / p[:, 2:] - dst) ** 2, axis=1)
        log_in = -np.log(2 * np.pi * sigma ** 2) - e2 / (2 * sigma ** 2)
        g, nll = ref_em(log_in, np.full(len(src), log_out), em_iters, 0.5)
        if nll < best[1]:
            best = (H, nll, g)
            need = min(len(samples), math.ceil(math.log(1 - conf) / math.log(1 - g ** 4)))
    return best[0], best[2], best[1], used


def test_mlesac_homography_loop_matches_reference(rng):
    n = 120
    src = rng.uniform(0, 320, (n, 2))
    dst = src + np.array([3.0, -2.0]) + rng.normal(0, 0.5, (n, 2))
    out = rng.random(n) < 0.4
    dst[out] += rng.uniform(-30, 30, (out.sum(), 2))
    samples = rng.integers(0, n, (200, 4))
    cov = np.tile([0.25, 0.0, 0.25], (n, 1))
    H, g, nll, used = K.mlesac_homography(src, dst, cov, -np.log(320 * 240.0), samples, 0.95, 8, 10)
    Hr, gr, nllr, usedr = ref_mlesac_homography(src, dst, 0.5, -np.log(320 * 240.0), samples, 0.95, 8, 10)
    assert used == usedr
    np.testing.assert_allclose(H, Hr, atol=1e-6)
    assert abs(g - gr) < 1e-9


def test_homography_r2_with_anisotropic_covariance(rng):
    H = np.array([[1.0, 0.02, 3.0], [0.01, 0.99, -1.0], [1e-4, 0.0, 1.0]])
    src = rng.uniform(0, 320, (30, 2))
    dst = rng.uniform(0, 320, (30, 2))
    A = rng.normal(0, 1, (30, 2, 2))
    C = A @ A.transpose(0, 2, 1) + 0.1 * np.eye(2)
    cov = np.c_[C[:, 0, 0], C[:, 0, 1], C[:, 1, 1]]
    r2, ld = K.homography_r2(H, src, dst, cov)
    p = np.c_[src, np.ones(30)] @ H.T
    e = dst - p[:, :2] / p[:, 2:]
    want = np.einsum("ni,nij,nj->n", e, np.linalg.inv(C), e)
    np.testing.assert_allclose(r2, want, rtol=1e-9)
    np.testing.assert_allclose(ld, np.log(np.linalg.det(C)), rtol=1e-9)


def test_contour_residual_matches_reference(rng):
    """Across-contour image residual plus disparity residual, against per-point numpy."""
    R = rotation(0.01, -0.03, 0.0)
    t = np.array([0.02, 0.0, -0.3])
    X = np.c_[rng.uniform(-2, 2, 25), rng.uniform(-1, 1, 25), rng.uniform(3, 12, 25)]
    o0 = project(X)
    o1 = project(X @ R.T + t) + rng.normal(0, 0.7, (25, 3))
    ang = rng.uniform(0, np.pi, 25)
    nrm = np.c_[np.cos(ang), np.sin(ang)]
    sd = np.full(25, 0.3)
    cov = np.tile([0.3, 0.05, 0.2], (25, 1))
    r2, dof = K.contour_residual_sq(R, t, o0, o1, sd, sd, cov, cov, nrm, GEOM.f_px, GEOM.cx, GEOM.cy, GEOM.fB)
    for i in range(25):
        def pred(d0):
            z = GEOM.fB / d0
            P = np.array([(o0[i, 0] - GEOM.cx) / GEOM.f_px * z, (o0[i, 1] - GEOM.cy) / GEOM.f_px * z, z])
            return project((R @ P + t)[None])[0]
        p = pred(o0[i, 2])
        j = (pred(o0[i, 2] + 1e-6) - pred(o0[i, 2] - 1e-6)) / 2e-6
        C = 2 * np.array([[0.3, 0.05], [0.05, 0.2]]) + 0.09 * np.outer(j[:2], j[:2])
        e_n = nrm[i] @ (o1[i, :2] - p[:2])
        want = e_n ** 2 / (nrm[i] @ C @ nrm[i]) + (o1[i, 2] - p[2]) ** 2 / (0.09 + (j[2] * 0.3) ** 2)
        assert abs(r2[i] - want) < 1e-5 * max(1.0, want)
    assert np.all(dof == 2)


def test_em_gamma_extreme_densities_match_reference(rng):
    # one side far below the other (no overflow): the posterior saturates, the likelihood stays finite
    log_in = np.r_[rng.normal(-3, 2, 50), [-900.0, 40.0, -5.0]]
    log_out = np.r_[np.full(50, -10.0), [-8.0, -700.0, -5.0]]
    g, nll = K.em_gamma(log_in, log_out, 6, 0.3)
    gr = 0.3
    for _ in range(6):
        post = [1.0 / (1.0 + math.exp(min(max(math.log(1 - gr) + lo - math.log(gr) - li, -700), 700)))
                for li, lo in zip(log_in, log_out)]
        gr = min(max(sum(post) / len(post), 1e-6), 1 - 1e-6)
    nllr = -sum(max(math.log(gr) + li, math.log(1 - gr) + lo)
                + math.log1p(math.exp(-abs(math.log(gr) + li - math.log(1 - gr) - lo)))
                for li, lo in zip(log_in, log_out))
    assert np.isfinite(nll) and abs(g - gr) < 1e-12 and abs(nll - nllr) < 1e-9 * abs(nllr)


def test_inlier_posterior_matches_reference(rng):
    log_in = rng.normal(-4, 30, 200)
    log_out = np.full(200, -12.0)
    for g in (1e-9, 0.3, 0.97, 1.0):
        gc = min(max(g, 1e-6), 1 - 1e-6)
        d = np.clip(np.log1p(-gc) + log_out - np.log(gc) - log_in, -50, 50)
        np.testing.assert_allclose(K.inlier_posterior(log_in, log_out, g), 1 / (1 + np.exp(d)), rtol=1e-13)


def test_stereo_jacobian_matches_central_differences(rng):
    """Gauss–Newton's Jacobian of the whitened residuals (projection, propagated depth noise and
    whitening all moving with the motion) against central differences of ``stereo_residuals``
    under the same left perturbation; with and without a current disparity."""
    g = (GEOM.f_px, GEOM.cx, GEOM.cy, GEOM.fB)
    h = 1e-6
    for trial in range(60):
        R, t = K.exp_so3(*rng.normal(0, 0.05, 3)), rng.normal(0, 0.2, 3)
        o0 = np.array([[rng.uniform(0, 320), rng.uniform(0, 240), rng.uniform(0.5, 30)]])
        o1 = o0 + np.array([[rng.normal(0, 3), rng.normal(0, 3), rng.normal(0, 0.5)]])
        if trial % 3 == 0:
            o1[0, 2] = np.nan
        sd0, sd1 = rng.uniform(0.1, 1, 1), rng.uniform(0.1, 1, 1)
        kxx, kyy = rng.uniform(0.01, 0.5, 2)
        cov = np.array([[kxx, rng.uniform(-0.5, 0.5) * math.sqrt(kxx * kyy), kyy]])
        none = np.zeros((1, 3))

        def res(Rq, tq):
            return K.stereo_residuals(Rq, tq, o0, o1, sd0, sd1, cov, none, *g)[0][0]

        J = np.empty((3, 6))
        w = K._stereo_point_jac(R, t, *o0[0], *o1[0], sd0[0], sd1[0], *cov[0], *g, J)
        ref = np.empty((3, 6))
        for j in range(6):
            d = np.zeros(6)
            d[j] = h
            plus = res(*K.perturb_motion(R, t, d))
            d[j] = -h
            ref[:, j] = (plus - res(*K.perturb_motion(R, t, d))) / (2 * h)
        np.testing.assert_allclose(w, res(R, t), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(J, ref, rtol=1e-6, atol=1e-6 * np.abs(ref).max())
    J = np.ones((3, 6))  # a point moved behind the camera: constant residuals
    w = K._stereo_point_jac(np.eye(3), np.array([0.0, 0.0, -50.0]), 160.0, 120.0, 5.0, 160.0, 120.0, 5.0,
                            0.3, 0.3, 0.1, 0.0, 0.1, *g, J)
    assert w == (1e3, 1e3, 0.0) and not J.any()


def test_refine_rigid_matches_python_loop(rng):
    """The EM-weighted Gauss–Newton refinement against the same loop written in Python."""
    R = rotation(0.01, -0.03, 0.02)
    t = np.array([0.04, -0.01, -0.25])
    n = 60
    X = np.c_[rng.uniform(-3, 3, n), rng.uniform(-1, 1.5, n), rng.uniform(2, 15, n)]
    o0 = project(X)
    o1 = project(X @ R.T + t) + rng.normal(0, 0.3, (n, 3))
    o1[:8, :2] += rng.uniform(5, 15, (8, 2))  # movers
    sd0 = np.full(n, 0.3)
    sd1 = np.full(n, 0.3)
    cov = np.tile([0.25, 0.0, 0.25], (n, 1))
    log_out = np.full(n, -np.log(320 * 240) - np.log(GEOM.fB / 0.3))
    g_args = (GEOM.f_px, GEOM.cx, GEOM.cy, GEOM.fB)
    R0, t0 = rotation(0.0, -0.02, 0.0), np.array([0.0, 0.0, -0.2])  # a rough start

    def score(R, t):
        comps, log_norm = K.stereo_residuals(R, t, o0, o1, sd0, sd1, cov, cov, *g_args)
        r2 = np.sum(comps ** 2, axis=1)
        g, nll = ref_em(log_norm - 0.5 * r2, log_out, 8, 0.5)
        return r2, log_norm - 0.5 * r2, g, nll

    Rr, tr = R0, t0
    r2, li, g, nll = score(Rr, tr)
    for _ in range(5):
        gc = min(max(g, 1e-6), 1 - 1e-6)
        w = 1 / (1 + np.exp(np.clip(np.log1p(-gc) + log_out - np.log(gc) - li, -50, 50)))
        R2, t2 = K.gn_motion(Rr, tr, o0, o1, sd0, sd1, cov, cov, w, *g_args, 1, 1e-6)
        r2b, lib, gb, nllb = score(R2, t2)
        if not nllb < nll:
            break
        gain = nll - nllb
        Rr, tr, r2, li, g, nll = R2, t2, r2b, lib, gb, nllb
        if gain < 1e-3:
            break
    Rk, tk, r2k, lik, gk, nllk = K.refine_rigid(R0, t0, o0, o1, sd0, sd1, cov, cov, *g_args, log_out, 8, 5,
                                                1e-6, 1e-3)
    np.testing.assert_allclose(Rk, Rr, atol=1e-9)
    np.testing.assert_allclose(tk, tr, atol=1e-9)
    np.testing.assert_allclose(r2k, r2, rtol=1e-8, atol=1e-9)
    assert abs(gk - g) < 1e-9 and abs(nllk - nll) < 1e-7 * abs(nll)
    assert np.allclose(Rk, R, atol=5e-3) and np.allclose(tk, t, atol=0.05)  # and it converged


def ref_judge_tracks(T, ref, xy, disp, sig, cov, edge, normal, near, spread, far, contour, contour_disp, steps,
                     sd_default):
    """Track by track, with the (reference-checked) stereo and contour residual kernels."""
    g = (GEOM.f_px, GEOM.cx, GEOM.cy, GEOM.fB)
    n = len(ref)
    r2, dof = np.full(n, np.nan), np.full(n, 3)
    for i, c in enumerate(ref):
        if c < 0:
            continue
        R, t = T[c, :3, :3].copy(), T[c, :3, 3].copy()
        c0, c1 = cov[i, c][None].copy(), cov[i, -1][None].copy()
        if not (edge[i, c] or edge[i, -1]):
            o0 = np.array([[*xy[i, c], disp[i, c]]])
            o1 = np.array([[*xy[i, -1], disp[i, -1]]])
            comps, _ = K.stereo_residuals(R, t, o0, o1, sig[i, c:c + 1].copy(), sig[i, -1:].copy(), c0, c1, *g)
            r2[i], dof[i] = np.sum(comps ** 2), 3 if np.isfinite(disp[i, -1]) else 2
        elif contour:
            dof[i] = 2
            nrm = normal[i, -1] if np.isfinite(normal[i, -1, 0]) else normal[i, c]
            d0 = near[i, c] if edge[i, c] else disp[i, c]
            d1 = (near[i, -1] if edge[i, -1] else disp[i, -1]) if contour_disp else np.nan
            if np.isfinite(nrm[0]) and np.isfinite(d0):
                sd = np.array([max(sd_default, spread[i]) if len(spread) else sd_default])
                # a thin near structure: the reference disparity anywhere from the far side's to the near's
                cands = np.linspace(far[i, c], d0, steps) if steps >= 2 and edge[i, c] and far[i, c] < d0 else [d0]
                best = None
                for dc in cands:
                    rr, dd = K.contour_residual_sq(R, t, np.array([[*xy[i, c], dc]]), np.array([[*xy[i, -1], d1]]),
                                                   sd, sd, c0, c1, nrm[None].copy(), *g)
                    if best is None or rr[0] / dd[0] < best[0] / best[1]:
                        best = (rr[0], dd[0])
                r2[i], dof[i] = best
    return r2, dof


def test_judge_tracks_matches_per_track_reference(rng):
    n, W = 80, 5
    T = np.full((W, 4, 4), np.nan)
    for c in range(W - 1):
        T[c] = np.eye(4)
        T[c, :3, :3] = rotation(*rng.normal(0, 0.02, 3))
        T[c, :3, 3] = rng.normal(0, 0.1, 3)
    X = np.c_[rng.uniform(-3, 3, n), rng.uniform(-1, 1.5, n), rng.uniform(2, 20, n)]
    obs = np.stack([project(X) + rng.normal(0, 0.5, (n, 3)) for _ in range(W)], axis=1)
    xy, disp = obs[..., :2].copy(), obs[..., 2].copy()
    disp[rng.random((n, W)) < 0.1] = np.nan
    sig = rng.uniform(0.15, 0.5, (n, W))
    cov = np.tile([0.3, 0.05, 0.2], (n, W, 1)) * rng.uniform(0.5, 2, (n, W, 1))
    edge = rng.random((n, W)) < 0.3
    ang = rng.uniform(0, 2 * np.pi, (n, W))
    normal = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    normal[rng.random((n, W)) < 0.2] = np.nan
    near = disp + rng.uniform(0, 2, (n, W))
    ref = rng.integers(-1, W - 1, n)
    spread = rng.uniform(0, 0.8, n)
    far = np.where(rng.random((n, W)) < 0.5, near - rng.uniform(0.5, 3, (n, W)), np.nan)  # thin structures
    g = (GEOM.f_px, GEOM.cx, GEOM.cy, GEOM.fB)
    cases = ((True, False, spread, 5), (True, True, np.zeros(0), 3), (False, False, spread, 5), (True, False, spread, 0))
    for contour, cdisp, sp, steps in cases:
        got = K.judge_tracks(T, ref, xy, disp, sig, cov, edge, normal, near, sp, far, contour, cdisp, steps, 0.35, *g)
        want = ref_judge_tracks(T, ref, xy, disp, sig, cov, edge, normal, near, sp, far, contour, cdisp, steps, 0.35)
        np.testing.assert_array_equal(got[1], want[1])
        np.testing.assert_allclose(got[0], want[0], rtol=1e-12)
        assert np.isfinite(got[0]).sum() > n // 3  # the case mix judges many tracks
    # the interval only ever lowers a contour track's residual, and does lower some
    plain = K.judge_tracks(T, ref, xy, disp, sig, cov, edge, normal, near, spread, far, True, False, 0, 0.35, *g)[0]
    relaxed = K.judge_tracks(T, ref, xy, disp, sig, cov, edge, normal, near, spread, far, True, False, 5, 0.35, *g)[0]
    fin = np.isfinite(plain)
    assert np.all(relaxed[fin] <= plain[fin]) and np.any(relaxed[fin] < plain[fin])


def _polar_reference(R):
    """The polar factor by SVD: the orthogonal matrix nearest to R."""
    U, _, Vt = np.linalg.svd(R)
    return U @ Vt


def test_polar_rotation_equals_the_svd_polar_factor_on_near_rotations():
    rng = np.random.default_rng(11)
    for scale in (0.0, 1e-15, 1e-9, 1e-4, 1e-2):
        for _ in range(20):
            w = rng.normal(0, 1, 3)
            Rt = K.exp_so3(w[0], w[1], w[2])
            R = Rt + rng.normal(0, scale, (3, 3))
            X, ok = K.polar_rotation(R, 1e-14, 6, 0.25)
            assert ok
            assert np.abs(X - _polar_reference(R)).max() < 1e-12
            assert np.abs(X.T @ X - np.eye(3)).max() <= 1e-14


def test_polar_rotation_declines_reflections_and_far_matrices():
    X, ok = K.polar_rotation(np.diag([1.0, 1.0, -1.0]), 1e-14, 6, 0.25)
    assert not ok and (X == np.diag([1.0, 1.0, -1.0])).all()
    M = np.array([[2.0, 0.3, 0.0], [0.0, 0.5, 0.0], [0.1, 0.0, 1.0]])
    X, ok = K.polar_rotation(M, 1e-14, 6, 0.25)
    assert not ok and (X == M).all()
