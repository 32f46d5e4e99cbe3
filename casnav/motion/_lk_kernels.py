"""numba kernel of pyramidal Lucas–Kanade point tracking (pure: numpy, numba, math and the lane
vectors of ``casnav._simd``).

The algorithm is OpenCV's ``calcOpticalFlowPyrLK`` (Bouguet's pyramidal LK, as in OpenCV 4-5's
``lkpyramid.cpp``), step for step, so that every parameter means what it meant there: from the
coarsest level down, the point's window of ``win`` × ``win`` pixels in the first image I (its
top-left corner at the point − (win − 1)/2, bilinearly interpolated) and the Scharr derivatives
of I there give the 2×2 gradient matrix G; a point whose G has its smaller eigenvalue / win²
below ``min_eig`` (or a determinant below float32 epsilon), in OpenCV's scaled units, is lost
at level 0 and skips a coarser level; then up to ``max_iter`` Newton steps
δ = −G⁻¹ Σ (J(x + d) − I(x))·∇I move the estimate in the second image J, stopping when |δ|² ≤
``eps2``, when δ reverses the last step (within 0.01 px in both axes: then half of δ is taken
back), or when the window leaves J's padded area (lost at level 0). The estimate doubles from a
level to the next finer one. The differences from OpenCV: float32 arithmetic instead of its
14-bit fixed-point weights and its intensities rounded to 1/32 gray level, so results agree to
a few thousandths of a pixel, not bit for bit.

Layout: a pyramid is three flat float32 arrays (the image, d/dx and d/dy, Scharr units: 32 ×
the gradient in gray levels per pixel) holding every level one after the other, each level
padded by ``win`` pixels at the top, left and bottom and by ``win + LANES·chunks`` at the right
(chunks = ⌈win / LANES⌉), the images by reflection (OpenCV's BORDER_REFLECT_101), the
derivatives by zeros; ``geom[level] = (offset, row stride, height, width)`` of the unpadded
level. One window row is ``chunks`` vectors of LANES columns; the columns past ``win`` are
loaded (the right padding keeps them inside the array) and masked out of every sum.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from casnav._simd import LANES, vadd, viota, vlike, vload, vlt, vmul, vsplat, vstore, vsub, vsum, vwhere

FLT_SCALE = 1.0 / (1 << 20)  # OpenCV's scale of G and b (Scharr units squared) for its thresholds
INTENSITY_SCALE = 32.0  # OpenCV's intensities are in 1/32 gray levels: δ carries this factor
FLT_EPSILON = float(np.finfo(np.float32).eps)
REVERSAL_PX = 0.01  # a step that undoes the previous one within this (both axes) ends the level


@njit(nogil=True, cache=True, fastmath=True, inline="always")
def _blend(p00, p01, p10, p11, w00, w01, w10, w11):
    """Bilinear blend of LANES pixels (p00), their right (p01), lower (p10) and lower-right (p11)
    neighbours."""
    return vadd(vadd(vmul(w00, p00), vmul(w01, p01)), vadd(vmul(w10, p10), vmul(w11, p11)))


@njit(nogil=True, cache=True, fastmath=True, inline="always")
def _corner(x, y):
    """The integer top-left pixel of a window whose corner is at (x, y) px, and the bilinear
    weights of its four neighbours (splatted)."""
    ix = int(math.floor(x))
    iy = int(math.floor(y))
    a = x - ix
    b = y - iy
    return (ix, iy, vsplat((1.0 - a) * (1.0 - b)), vsplat(a * (1.0 - b)), vsplat((1.0 - a) * b),
            vsplat(a * b))


@njit(nogil=True, cache=True, inline="always")
def _outside(ix, iy, w, h, win):
    """A window at (ix, iy) leaves the padded area of a w × h level (OpenCV's test)."""
    return ix < -win or ix >= w or iy < -win or iy >= h


@njit(nogil=True, cache=True, fastmath=True)
def track_points(i_img, i_dx, i_dy, i_geom, j_img, j_geom, pts, guess, win, top, max_iter, eps2, min_eig,
                 patch, out, status):
    """Track ``pts`` (N, 2) float32 px from pyramid I to pyramid J (module doc; ``geom``
    (levels + 1, 4) int64), from level ``top`` (at most the pyramids' levels) down, starting at
    ``guess`` (N, 2) float32 px in J (level-0 px, scaled to level ``top``; ``pts`` itself for
    OpenCV's default, as OpenCV's OPTFLOW_USE_INITIAL_FLOW takes its nextPts). Out: out (N, 2)
    float32 px, the tracked positions; status (N,) uint8, 1 = tracked, 0 = lost (left the image
    or too little texture at level 0). Scratch: patch (3, win · chunks · LANES) float32 (the
    interpolated window of I and its derivatives). No allocation."""
    n = pts.shape[0]
    pad = win
    chunks = (win + LANES - 1) // LANES
    half = (win - 1) * 0.5
    area = float(win * win)
    zero = vsplat(0.0)
    one = vsplat(1.0)
    lane = viota()
    pi = patch[0]
    px_ = patch[1]
    py_ = patch[2]
    for k in range(n):
        ok = 1
        rx = 0.0  # the estimate in J (centre of the window), at the current level
        ry = 0.0
        for lev in range(top, -1, -1):
            ioff, istride, ih, iw = i_geom[lev, 0], i_geom[lev, 1], i_geom[lev, 2], i_geom[lev, 3]
            joff, jstride, jh, jw = j_geom[lev, 0], j_geom[lev, 1], j_geom[lev, 2], j_geom[lev, 3]
            sc = 1.0 / (1 << lev)
            ppx = pts[k, 0] * sc
            ppy = pts[k, 1] * sc
            if lev == top:
                rx, ry = guess[k, 0] * sc, guess[k, 1] * sc
            else:
                rx, ry = rx * 2.0, ry * 2.0
            ppx -= half
            ppy -= half
            ix, iy, w00, w01, w10, w11 = _corner(ppx, ppy)
            if _outside(ix, iy, iw, ih, win):
                if lev == 0:
                    ok = 0
                continue
            g11 = zero
            g12 = zero
            g22 = zero
            for c in range(chunks):  # down each column strip, a row's lower pixels are the next row's upper
                o = ioff + (iy + pad) * istride + ix + pad + c * LANES
                m = vwhere(vlt(lane, vlike(win - c * LANES, lane)), one, zero)  # columns of the window
                i0, i1 = vload(i_img, o), vload(i_img, o + 1)
                x0, x1 = vload(i_dx, o), vload(i_dx, o + 1)
                y0, y1 = vload(i_dy, o), vload(i_dy, o + 1)
                for r in range(win):
                    o += istride
                    i2, i3 = vload(i_img, o), vload(i_img, o + 1)
                    x2, x3 = vload(i_dx, o), vload(i_dx, o + 1)
                    y2, y3 = vload(i_dy, o), vload(i_dy, o + 1)
                    iv = _blend(i0, i1, i2, i3, w00, w01, w10, w11)
                    dx = vmul(_blend(x0, x1, x2, x3, w00, w01, w10, w11), m)
                    dy = vmul(_blend(y0, y1, y2, y3, w00, w01, w10, w11), m)
                    s = (r * chunks + c) * LANES
                    vstore(pi, s, iv)
                    vstore(px_, s, dx)
                    vstore(py_, s, dy)
                    g11 = vadd(g11, vmul(dx, dx))
                    g12 = vadd(g12, vmul(dx, dy))
                    g22 = vadd(g22, vmul(dy, dy))
                    i0, i1, x0, x1, y0, y1 = i2, i3, x2, x3, y2, y3
            a11 = vsum(g11) * FLT_SCALE
            a12 = vsum(g12) * FLT_SCALE
            a22 = vsum(g22) * FLT_SCALE
            det = a11 * a22 - a12 * a12
            lam = (a22 + a11 - math.sqrt((a11 - a22) * (a11 - a22) + 4.0 * a12 * a12)) / (2.0 * area)
            if lam < min_eig or det < FLT_EPSILON:
                if lev == 0:
                    ok = 0
                continue
            inv = 1.0 / det
            nx = rx - half
            ny = ry - half
            pdx = 0.0
            pdy = 0.0
            for j in range(max_iter):
                jx, jy, w00, w01, w10, w11 = _corner(nx, ny)
                if _outside(jx, jy, jw, jh, win):
                    if lev == 0:
                        ok = 0
                    break
                b1 = zero
                b2 = zero
                for c in range(chunks):
                    o = joff + (jy + pad) * jstride + jx + pad + c * LANES
                    j0, j1 = vload(j_img, o), vload(j_img, o + 1)
                    for r in range(win):
                        o += jstride
                        j2, j3 = vload(j_img, o), vload(j_img, o + 1)
                        s = (r * chunks + c) * LANES
                        diff = vsub(_blend(j0, j1, j2, j3, w00, w01, w10, w11), vload(pi, s))
                        b1 = vadd(b1, vmul(diff, vload(px_, s)))
                        b2 = vadd(b2, vmul(diff, vload(py_, s)))
                        j0, j1 = j2, j3
                e1 = vsum(b1) * (INTENSITY_SCALE * FLT_SCALE)
                e2 = vsum(b2) * (INTENSITY_SCALE * FLT_SCALE)
                ddx = (a12 * e2 - a22 * e1) * inv
                ddy = (a12 * e1 - a11 * e2) * inv
                nx += ddx
                ny += ddy
                rx = nx + half
                ry = ny + half
                if ddx * ddx + ddy * ddy <= eps2:
                    break
                if j > 0 and abs(ddx + pdx) < REVERSAL_PX and abs(ddy + pdy) < REVERSAL_PX:
                    rx -= ddx * 0.5
                    ry -= ddy * 0.5
                    break
                pdx = ddx
                pdy = ddy
        out[k, 0] = rx
        out[k, 1] = ry
        status[k] = ok


@njit(nogil=True, cache=True)
def window_differences(i_img, i_geom, j_img, j_geom, pts_i, pts_j, win, out):
    """Mean absolute difference, gray levels, of the ``win`` × ``win`` window of level 0 of I
    centred at ``pts_i`` (N, 2) float32 px and that of J at ``pts_j``, both bilinearly
    interpolated as ``track_points`` samples them (the module doc's layout). Out: out (N,)
    float32, NaN where either window leaves the padded area. No allocation."""
    pad = win
    half = (win - 1) * 0.5
    ioff, istride, ih, iw = i_geom[0, 0], i_geom[0, 1], i_geom[0, 2], i_geom[0, 3]
    joff, jstride, jh, jw = j_geom[0, 0], j_geom[0, 1], j_geom[0, 2], j_geom[0, 3]
    for k in range(pts_i.shape[0]):
        x = pts_i[k, 0] - half
        y = pts_i[k, 1] - half
        u = pts_j[k, 0] - half
        v = pts_j[k, 1] - half
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(u) and math.isfinite(v)):
            out[k] = np.nan
            continue
        ix = int(math.floor(x))
        iy = int(math.floor(y))
        jx = int(math.floor(u))
        jy = int(math.floor(v))
        if _outside(ix, iy, iw, ih, win) or _outside(jx, jy, jw, jh, win):
            out[k] = np.nan
            continue
        a, b = x - ix, y - iy
        c, d = u - jx, v - jy
        total = 0.0
        for r in range(win):
            oi = ioff + (iy + pad + r) * istride + ix + pad
            oj = joff + (jy + pad + r) * jstride + jx + pad
            for q in range(win):
                p = oi + q
                vi = ((1.0 - a) * (1.0 - b) * i_img[p] + a * (1.0 - b) * i_img[p + 1]
                      + (1.0 - a) * b * i_img[p + istride] + a * b * i_img[p + istride + 1])
                p = oj + q
                vj = ((1.0 - c) * (1.0 - d) * j_img[p] + c * (1.0 - d) * j_img[p + 1]
                      + (1.0 - c) * d * j_img[p + jstride] + c * d * j_img[p + jstride + 1])
                total += abs(vj - vi)
        out[k] = total / (win * win)


SCHARR_SIDE = 3.0  # Scharr's smoothing weights across the derivative: 3, 10, 3
SCHARR_CENTRE = 10.0


@njit(nogil=True, cache=True)
def scharr_derivatives(image, geom, win, dx, dy):
    """Fill dx and dy (flat float32, the module doc's layout) with the Scharr derivatives of each
    level of ``image`` (its padded levels, ``geom`` (levels + 1, 4) int64, padding ``win`` px at
    the top, left and bottom, at least ``LANES`` + 1 more at the right): d/dx = [-1, 0, 1] across
    × [3, 10, 3] down at each pixel of a level, d/dy its transpose, taken on the reflected
    padding, which is ``cv2.Scharr(level, cv2.CV_32F, ...)`` with its BORDER_REFLECT_101 (the
    values are integers below 2^24, exact in any order of summation), and zeros in the padding.
    A row is done in vectors of LANES pixels; the last one runs into the right padding, which is
    zeroed after it."""
    side = vsplat(SCHARR_SIDE)
    centre = vsplat(SCHARR_CENTRE)
    zero = np.float32(0.0)
    for lev in range(geom.shape[0]):
        off, stride, lh, lw = geom[lev, 0], geom[lev, 1], geom[lev, 2], geom[lev, 3]
        end = off + (lh + 2 * win) * stride
        dx[off:off + win * stride] = zero
        dy[off:off + win * stride] = zero
        dx[off + (win + lh) * stride:end] = zero
        dy[off + (win + lh) * stride:end] = zero
        for y in range(win, win + lh):
            row = off + y * stride
            up = row - stride
            down = row + stride
            for x in range(row + win, row + win + lw, LANES):
                u = up - row + x
                d = down - row + x
                vstore(dx, x, vadd(vadd(vmul(vsub(vload(image, u + 1), vload(image, u - 1)), side),
                                        vmul(vsub(vload(image, x + 1), vload(image, x - 1)), centre)),
                                   vmul(vsub(vload(image, d + 1), vload(image, d - 1)), side)))
                vstore(dy, x, vadd(vadd(vmul(vsub(vload(image, d - 1), vload(image, u - 1)), side),
                                        vmul(vsub(vload(image, d), vload(image, u)), centre)),
                                   vmul(vsub(vload(image, d + 1), vload(image, u + 1)), side)))
            dx[row:row + win] = zero
            dy[row:row + win] = zero
            dx[row + win + lw:row + stride] = zero
            dy[row + win + lw:row + stride] = zero
