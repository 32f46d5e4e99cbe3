"""The LK kernel equals a slow, obvious float64 reference of the same algorithm (OpenCV's pyramidal
LK as ``casnav.motion._lk_kernels`` describes it), written on the unpadded pyramid levels."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from casnav.motion import lucas_kanade as L
from casnav.motion._lk_kernels import FLT_EPSILON, FLT_SCALE, INTENSITY_SCALE, REVERSAL_PX


def _reflect(i, n):
    """BORDER_REFLECT_101 index."""
    while i < 0 or i >= n:
        i = -i if i < 0 else 2 * (n - 1) - i
    return i


def _patch(img, x0, y0, size, zero_outside):
    """img[y0:y0+size, x0:x0+size], reflected (or zero) outside, float64."""
    h, w = img.shape
    out = np.zeros((size, size))
    for r in range(size):
        for c in range(size):
            y, x = y0 + r, x0 + c
            if 0 <= y < h and 0 <= x < w:
                out[r, c] = img[y, x]
            elif not zero_outside:
                out[r, c] = img[_reflect(y, h), _reflect(x, w)]
    return out


def _bilinear(p, a, b):
    return ((1 - a) * (1 - b) * p[:-1, :-1] + a * (1 - b) * p[:-1, 1:] + (1 - a) * b * p[1:, :-1]
            + a * b * p[1:, 1:])


def reference_lk(levels_i, levels_j, pts, win, max_iter, eps, guess=None):
    """(N, 2) positions and (N,) status, one point and one window pixel at a time; the search
    starts at ``guess`` (N, 2) level-0 px in J (None: at the points), on the coarsest level given."""
    half = (win - 1) * 0.5
    top = len(levels_i) - 1
    pts = np.asarray(pts, np.float64)
    guess = pts if guess is None else np.asarray(guess, np.float64)
    out, status = [], []
    for (px, py), (gx0, gy0) in zip(pts, guess):
        ok = True
        rx = ry = 0.0
        for lev in range(top, -1, -1):
            img_i, img_j = levels_i[lev], levels_j[lev]
            dx = cv2.Scharr(img_i, cv2.CV_16S, 1, 0).astype(np.float64)
            dy = cv2.Scharr(img_i, cv2.CV_16S, 0, 1).astype(np.float64)
            h, w = img_i.shape
            ppx, ppy = px / 2 ** lev, py / 2 ** lev
            rx, ry = (gx0 / 2 ** lev, gy0 / 2 ** lev) if lev == top else (rx * 2, ry * 2)
            ix, iy = math.floor(ppx - half), math.floor(ppy - half)
            if not (-win <= ix < w and -win <= iy < h):
                ok = ok and lev > 0
                continue
            a, b = ppx - half - ix, ppy - half - iy
            iv = _bilinear(_patch(img_i, ix, iy, win + 1, False), a, b)
            gx = _bilinear(_patch(dx, ix, iy, win + 1, True), a, b)
            gy = _bilinear(_patch(dy, ix, iy, win + 1, True), a, b)
            a11, a12, a22 = (float((u * v).sum()) * FLT_SCALE for u, v in ((gx, gx), (gx, gy), (gy, gy)))
            det = a11 * a22 - a12 * a12
            lam = (a11 + a22 - math.sqrt((a11 - a22) ** 2 + 4 * a12 * a12)) / (2 * win * win)
            if lam < L.MIN_EIG_THRESHOLD or det < FLT_EPSILON:
                ok = ok and lev > 0
                continue
            nx, ny = rx - half, ry - half
            prev = (0.0, 0.0)
            for j in range(max_iter):
                jx, jy = math.floor(nx), math.floor(ny)
                if not (-win <= jx < w and -win <= jy < h):
                    ok = ok and lev > 0
                    break
                jv = _bilinear(_patch(img_j, jx, jy, win + 1, False), nx - jx, ny - jy)
                e1 = float(((jv - iv) * gx).sum()) * INTENSITY_SCALE * FLT_SCALE
                e2 = float(((jv - iv) * gy).sum()) * INTENSITY_SCALE * FLT_SCALE
                d = ((a12 * e2 - a22 * e1) / det, (a12 * e1 - a11 * e2) / det)
                nx, ny = nx + d[0], ny + d[1]
                rx, ry = nx + half, ny + half
                if d[0] ** 2 + d[1] ** 2 <= eps ** 2:
                    break
                if j > 0 and abs(d[0] + prev[0]) < REVERSAL_PX and abs(d[1] + prev[1]) < REVERSAL_PX:
                    rx, ry = rx - d[0] * 0.5, ry - d[1] * 0.5
                    break
                prev = d
        out.append((rx, ry))
        status.append(ok)
    return np.array(out), np.array(status)


def _levels(img, n):
    out = [img]
    for _ in range(n):
        out.append(cv2.pyrDown(out[-1]))
    return out


def _texture(rng, h, w, blur_px=1.5):
    img = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), blur_px)
    img = (img - img.min()) / (img.max() - img.min())
    return np.clip(img * 255, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("win, levels", [(9, 2), (7, 1), (21, 1)])
def test_kernel_equals_the_reference_inside_at_the_borders_and_on_flat_ground(win, levels):
    rng = np.random.default_rng(win)
    h, w = 60, 84
    a = _texture(rng, h, w)
    a[:, 50:] = 128  # a flat area: too little texture, lost at level 0
    shift = np.float32([[1, 0, 1.37], [0, 1, -0.62]])
    b = cv2.warpAffine(a, shift, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)
    pts = np.vstack([rng.uniform([12, 12], [38, 48], (25, 2)),    # textured inside
                     rng.uniform([72, 12], [80, 48], (4, 2)),     # flat
                     [[0.3, 0.2], [83.6, 59.5], [-3.0, 20.0], [2.0, 58.9], [200.0, 10.0]]]).astype(np.float32)
    pa, pb = L.build_pyramid(a, win, levels), L.build_pyramid(b, win, levels)
    assert pa.levels == levels
    got, st = L.track(pa, pb, pts, 10, 0.01)
    want, st_ref = reference_lk(_levels(a, levels), _levels(b, levels), pts, win, 10, 0.01)
    np.testing.assert_array_equal(st, st_ref)
    assert st[:25].all() and not st[25:29].any() and not st[-1]
    d = np.abs(got - want)
    assert d.max() < 1e-3  # float32 against float64 (measured: 2e-6 px)
    assert np.median(d) < 1e-5


def test_tracking_leaves_the_pyramids_unchanged_and_an_image_against_itself_does_not_move():
    rng = np.random.default_rng(3)
    a = _texture(rng, 40, 50)
    pa = L.build_pyramid(a, 9, 2)
    before = (pa.image.copy(), pa.dx.copy(), pa.dy.copy())
    pts = rng.uniform(0, 40, (7, 2)).astype(np.float32)
    out, st = L.track(pa, pa, pts, 10, 0.01)
    for x, y in zip(before, (pa.image, pa.dx, pa.dy)):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_allclose(out[st], pts[st], atol=1e-3)  # an image against itself: no motion


@pytest.mark.parametrize("levels", [0, 1, 2])
def test_a_search_from_a_guess_over_fewer_levels_equals_the_reference(levels):
    rng = np.random.default_rng(40 + levels)
    h, w = 60, 84
    a = _texture(rng, h, w)
    shift = np.float32([[1, 0, 3.3], [0, 1, -2.1]])
    b = cv2.warpAffine(a, shift, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)
    pts = rng.uniform([12, 12], [70, 48], (30, 2)).astype(np.float32)
    guess = (pts + rng.normal(0, 1.5, pts.shape) + (3.3, -2.1)).astype(np.float32)
    pa, pb = L.build_pyramid(a, 9, 2), L.build_pyramid(b, 9, 2)
    got, st = L.track(pa, pb, pts, 10, 0.01, guess_px=guess, levels=levels)
    want, st_ref = reference_lk(_levels(a, levels), _levels(b, levels), pts, 9, 10, 0.01, guess=guess)
    np.testing.assert_array_equal(st, st_ref)
    assert np.abs(got - want).max() < 1e-3
    assert np.median(np.linalg.norm(got[st] - pts[st] - (3.3, -2.1), axis=1)) < 0.05  # and it finds the shift
    # with the points themselves as the guess over every level, it is the default search
    d, std = L.track(pa, pb, pts, 10, 0.01)
    g, stg = L.track(pa, pb, pts, 10, 0.01, guess_px=pts, levels=2)
    np.testing.assert_array_equal(d, g)
    np.testing.assert_array_equal(std, stg)


def _reference_difference(img_a, img_b, pa, pb, win):
    """Mean |B - A| of the win x win windows centred at pa in A and pb in B, bilinear, float64."""
    half = (win - 1) * 0.5
    out = []
    for (x, y), (u, v) in zip(np.asarray(pa, np.float64), np.asarray(pb, np.float64)):
        ix, iy, jx, jy = math.floor(x - half), math.floor(y - half), math.floor(u - half), math.floor(v - half)
        wa = _bilinear(_patch(img_a, ix, iy, win + 1, False), x - half - ix, y - half - iy)
        wb = _bilinear(_patch(img_b, jx, jy, win + 1, False), u - half - jx, v - half - jy)
        out.append(np.abs(wb - wa).mean())
    return np.array(out)


def test_window_differences_equal_the_reference_and_leave_nan_outside():
    rng = np.random.default_rng(8)
    a, b = _texture(rng, 50, 70), _texture(rng, 50, 70)
    pa = rng.uniform((-2, -2), (72, 52), (40, 2)).astype(np.float32)
    pb = np.clip(pa + rng.normal(0, 3, pa.shape), -4.5, (73.5, 53.5)).astype(np.float32)  # windows inside the padding
    far = np.float32([[-30.0, 10.0], [10.0, 90.0], [np.nan, 5.0]])
    A, B = L.build_pyramid(a, 9, 1), L.build_pyramid(b, 9, 1)
    got = L.window_difference(A, B, np.vstack([pa, far]), np.vstack([pb, pa[:3]]))
    np.testing.assert_allclose(got[:40], _reference_difference(a, b, pa, pb, 9), rtol=1e-4, atol=1e-3)
    assert np.isnan(got[40:]).all()
    same = L.window_difference(A, A, pa, pa)
    np.testing.assert_allclose(same, 0.0, atol=1e-4)  # a window against itself


def _reference_scharr(img, ox):
    """Scharr d/dx (ox) or d/dy of img (H, W) at each pixel, reflected at the border, float64."""
    h, w = img.shape
    out = np.zeros((h, w))
    for y in range(h):
        for x in range(w):
            p = _patch(img, x - 1, y - 1, 3, zero_outside=False)
            if not ox:
                p = p.T
            out[y, x] = 3 * (p[0, 2] - p[0, 0]) + 10 * (p[1, 2] - p[1, 0]) + 3 * (p[2, 2] - p[2, 0])
    return out


@pytest.mark.parametrize("h, w, win", [(23, 37, 9), (9, 40, 15), (4, 3, 1)])
def test_scharr_derivatives_equal_the_reference_and_zero_the_padding(h, w, win):
    from casnav.motion._lk_kernels import scharr_derivatives

    img = np.random.default_rng(h * w).integers(0, 256, (h, w), dtype=np.uint8)
    p = L.build_pyramid(img, win, 1)
    p.dx[:] = np.nan  # the kernel writes every element
    p.dy[:] = np.nan
    scharr_derivatives(p.image, p.geom, win, p.dx, p.dy)
    level = img
    for k in range(p.levels + 1):
        if k:
            level = cv2.pyrDown(level)
        off, stride, lh, lw = p.geom[k]
        for d, ox in ((p.dx, True), (p.dy, False)):
            got = d[off:off + (lh + 2 * win) * stride].reshape(-1, stride)
            want = np.zeros(got.shape)
            want[win:win + lh, win:win + lw] = _reference_scharr(level, ox)
            np.testing.assert_array_equal(got, want)
