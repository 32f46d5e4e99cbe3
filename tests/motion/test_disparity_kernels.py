"""The scanline LK kernel of the tracks' disparities equals a slow, obvious float64 reference of
the same Gauss–Newton fit, and finds known shifts, gains and offsets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from casnav.motion._disparity_kernels import refine_disparities


def _sample(img, x, y):
    """Bilinear sample of img at (x, y), written out."""
    x0, y0 = math.floor(x), math.floor(y)
    ax, ay = x - x0, y - y0
    f = img.astype(np.float64)
    return ((1 - ax) * (1 - ay) * f[y0, x0] + ax * (1 - ay) * f[y0, x0 + 1]
            + (1 - ax) * ay * f[y0 + 1, x0] + ax * ay * f[y0 + 1, x0 + 1])


def reference(left, right, pts, d0, half, max_iterations, epsilon_px, max_change_px):
    """One point, one window pixel and one step at a time; numpy's solver for the 3x3 steps."""
    h, w = left.shape
    offs = [(u, v) for v in range(-half, half + 1) for u in range(-half, half + 1)]
    m = len(offs)
    d_out, s_out = np.full(len(pts), np.nan), np.full(len(pts), np.nan)
    for i, ((x, y), d) in enumerate(zip(pts, d0)):
        if not np.isfinite(d) or x - half < 0 or x + half >= w - 1 or y - half < 0 or y + half >= h - 1:
            continue
        t = np.array([_sample(left, x + u, y + v) for u, v in offs])
        if t.var() <= 0:
            continue

        def inside(dd):
            return x - dd - half - 1 >= 0 and x - dd + half + 1 < w - 1

        def window(dd):
            r = np.array([_sample(right, x - dd + u, y + v) for u, v in offs])
            rx = np.array([0.5 * (_sample(right, x - dd + u + 1, y + v) - _sample(right, x - dd + u - 1, y + v))
                           for u, v in offs])
            return r, rx

        if not inside(d):
            continue
        r, _ = window(d)
        a = math.sqrt(t.var() / r.var()) if r.var() > 0 else np.nan
        if not np.isfinite(a):
            continue
        b = t.mean() - a * r.mean()
        ok, hdd, s2 = True, np.nan, np.nan
        for it in range(max_iterations + 1):
            if not inside(d):
                ok = False
                break
            r, rx = window(d)
            e = a * r + b - t
            J = np.column_stack((-a * rx, r, np.ones(m)))
            H = J.T @ J
            if not np.linalg.det(H) > 0:
                ok = False
                break
            hdd = np.linalg.inv(H)[0, 0]
            s2 = float(e @ e)
            if it == max_iterations:
                break
            step = -np.linalg.solve(H, J.T @ e)
            d, a, b = d + step[0], a + step[1], b + step[2]
            if abs(step[0]) < epsilon_px:
                if not inside(d):
                    ok = False
                    break
                r, _ = window(d)
                e = a * r + b - t
                s2 = float(e @ e)
                break
        if not ok or not 0.5 <= a <= 2.0 or not abs(d - d0[i]) <= max_change_px:
            continue
        d_out[i] = d
        s_out[i] = math.sqrt(s2 / (m - 3) * hdd)
    return d_out, s_out


def _waves(rng, n=14):
    """A smooth random texture, a sum of plane waves of 6-30 px periods, as a function of (x, y)."""
    k = rng.uniform(2 * np.pi / 30, 2 * np.pi / 6, n) * np.exp(1j * rng.uniform(0, 2 * np.pi, n))
    phase, amp = rng.uniform(0, 2 * np.pi, n), rng.uniform(8, 16, n)
    return lambda x, y: 128 + sum(a * np.sin(kk.real * x + kk.imag * y + ph) for kk, ph, a in zip(k, phase, amp))


def _pair(rng, h=60, w=90, shift_px=3.3, gain=1.03, offset=5.0, noise_dn=0.0):
    """Left texture and a right image R(x) = gain * L(x + shift) + offset (+ noise), uint8, both
    sampled from one continuous texture: the left point x sits at x - shift in the right image,
    disparity ``shift_px``."""
    tex = _waves(rng)
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    left = tex(x, y)
    right = gain * tex(x + shift_px, y) + offset
    right = right + rng.normal(0.0, noise_dn, right.shape) if noise_dn else right
    return np.clip(np.rint(left), 0, 255).astype(np.uint8), np.clip(np.rint(right), 0, 255).astype(np.uint8)


def test_kernel_equals_reference_on_random_pairs():
    rng = np.random.default_rng(11)
    for trial in range(4):
        shift = rng.uniform(0.5, 8.0)
        left, right = _pair(rng, shift_px=shift, gain=rng.uniform(0.95, 1.05), offset=rng.uniform(-8, 8),
                            noise_dn=2.0)
        n = 25
        pts = np.column_stack((rng.uniform(-2, 92, n), rng.uniform(-2, 62, n)))  # some leave the image
        d0 = shift + rng.uniform(-0.9, 0.9, n)
        d0[3] = np.nan
        half = int(rng.integers(2, 6))
        got_d, got_s = refine_disparities(left, right, pts, d0, half, 10, 0.01, 1.0)
        ref_d, ref_s = reference(left, right, pts, d0, half, 10, 0.01, 1.0)
        np.testing.assert_array_equal(np.isnan(got_d), np.isnan(ref_d))
        np.testing.assert_allclose(got_d, ref_d, rtol=0, atol=1e-9)
        np.testing.assert_allclose(got_s, ref_s, rtol=1e-7)
        assert np.isfinite(got_d).sum() >= n // 2, trial  # the comparison is not of NaNs alone


@pytest.mark.parametrize("shift_px", [0.25, 2.6, 7.45])
def test_kernel_finds_a_known_shift_across_gain_and_offset(shift_px):
    rng = np.random.default_rng(int(shift_px * 100))
    left, right = _pair(rng, shift_px=shift_px, gain=1.04, offset=-6.0)
    pts = np.column_stack((rng.uniform(20, 70, 30), rng.uniform(10, 50, 30)))
    d, s = refine_disparities(left, right, pts, np.full(30, shift_px) + rng.uniform(-0.8, 0.8, 30), 5, 10, 0.01, 1.0)
    assert np.isfinite(d).all()
    assert np.max(np.abs(d - shift_px)) < 0.05  # from starts up to 0.8 px off; uint8 rounding and bilinear sampling leave ~0.02
    assert np.all(s < 0.02)


def test_kernel_refuses_what_it_cannot_refine():
    rng = np.random.default_rng(2)
    left, right = _pair(rng, shift_px=2.0)
    flat = np.full_like(left, 120)
    pts = np.array([[45.0, 30.0], [45.0, 30.0], [2.0, 30.0], [45.0, 1.0], [45.0, 30.0], [45.0, 30.0]])
    d0 = np.array([np.nan, 2.0, 2.0, 2.0, 2.0, 44.0])
    d, s = refine_disparities(left, right, pts, d0, 4, 10, 0.01, 1.0)
    assert np.isnan(d[0])            # no starting disparity
    assert np.isfinite(d[1])         # the control
    assert np.isnan(d[2])            # left window leaves the image
    assert np.isnan(d[3])            # ... at the top
    assert np.isnan(d[5])            # the right window would leave the image
    d, _ = refine_disparities(flat, right, pts[1:2], d0[1:2], 4, 10, 0.01, 1.0)
    assert np.isnan(d[0])            # no texture in the left window
    # a start 3 px off lands on the true shift, more than max_change_px from the start
    d, _ = refine_disparities(left, right, pts[1:2], np.array([2.9]), 4, 20, 0.01, 0.5)
    assert np.isnan(d[0])


def test_sigma_follows_the_scatter_of_noisy_estimates():
    """Over many noise draws, the spread of the estimates is of the order of the reported
    sigma (the Cramér–Rao bound of the window, from its own residual), and grows with noise."""
    rng = np.random.default_rng(7)
    spreads, sigmas = [], []
    for noise in (2.0, 6.0):
        est, sig = [], []
        tex = _waves(np.random.default_rng(1))
        y, x = np.mgrid[0:60, 0:90].astype(np.float64)
        for _ in range(40):
            left = tex(x, y) + rng.normal(0, noise, x.shape)
            right = tex(x + 3.4, y) + rng.normal(0, noise, x.shape)
            L = np.clip(np.rint(left), 0, 255).astype(np.uint8)
            R = np.clip(np.rint(right), 0, 255).astype(np.uint8)
            d, s = refine_disparities(L, R, np.array([[45.0, 30.0]]), np.array([3.0]), 5, 10, 0.01, 1.0)
            est.append(d[0])
            sig.append(s[0])
        spreads.append(np.std(est))
        sigmas.append(np.median(sig))
        assert 0.5 < spreads[-1] / sigmas[-1] < 2.0, (noise, spreads[-1], sigmas[-1])
    assert spreads[1] > 2 * spreads[0] and sigmas[1] > 2 * sigmas[0]
