"""numba kernel of the tracks' sub-pixel disparity: a 1-D Lucas–Kanade search along the
rectified scanline of the right image, with a gain and an offset between the cameras. Pure:
imports only numpy, numba and math."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(nogil=True, cache=True, inline="always")
def _row_samples(img, x, y, count, out):
    """out[c] = img bilinear at (x + c, y) for c in [0, count): the same fractional weights for
    every sample; the caller keeps the samples inside the image."""
    x0 = int(math.floor(x))
    y0 = int(math.floor(y))
    ax = x - x0
    ay = y - y0
    for c in range(count):
        top = (1.0 - ax) * float(img[y0, x0 + c]) + ax * float(img[y0, x0 + c + 1])
        bottom = (1.0 - ax) * float(img[y0 + 1, x0 + c]) + ax * float(img[y0 + 1, x0 + c + 1])
        out[c] = (1.0 - ay) * top + ay * bottom


@njit(nogil=True, cache=True, inline="always")
def _window_samples(img, x_left, y, half, strip, out):
    """out[k] = img bilinear over the (2·half + 1)² window whose top-left sample is (x_left,
    y − half), row by row (k = row · side + column); strip: a (≥ side,) scratch row."""
    side = 2 * half + 1
    k = 0
    for v in range(-half, half + 1):
        _row_samples(img, x_left, y + v, side, strip)
        for c in range(side):
            out[k] = strip[c]
            k += 1


@njit(nogil=True, cache=True)
def refine_disparities(left, right, pts, d0, half, max_iterations, epsilon_px, max_change_px):
    """((N,) float64 disparity px, (N,) float64 its 1-sigma px) of points pts (N, 2) px of the
    left image, refined from d0 (N,) px by Gauss–Newton on the window model

        a · R(x − d + u, y + v) + b = L(x + u, y + v),   u, v in [−half, half]

    (left, right: (H, W) uint8 rectified images; d, the gain a and the offset b all unknown,
    from d0, a = σ_L/σ_R, b matching the window means). Each image sample is bilinear; R's
    x-derivative is the central difference of samples 1 px apart. Stops when |Δd| <
    ``epsilon_px`` or after ``max_iterations`` steps. The sigma is the Cramér–Rao bound from the
    window's own residual: sqrt(s² · (JᵀJ)⁻¹_dd) with s² = Σe² / (n − 3). Both are NaN where d0 is
    not finite, a window (plus the derivative's 1 px) leaves either image, the window has no
    texture, the gain leaves [0.5, 2], or d ends more than ``max_change_px`` from d0."""
    h, w = left.shape
    n = pts.shape[0]
    side = 2 * half + 1
    m = side * side
    d_out = np.full(n, np.nan)
    s_out = np.full(n, np.nan)
    tmpl = np.empty(m)
    win = np.empty(m)
    strip = np.empty(side + 2)
    for i in range(n):
        x = pts[i, 0]
        y = pts[i, 1]
        d = d0[i]
        if not math.isfinite(d) or not (math.isfinite(x) and math.isfinite(y)):
            continue
        if x - half < 0.0 or x + half >= w - 1 or y - half < 0.0 or y + half >= h - 1:
            continue
        # template and its mean / spread
        _window_samples(left, x - half, y, half, strip, tmpl)
        mt = 0.0
        for k in range(m):
            mt += tmpl[k]
        mt /= m
        vt = 0.0
        for k in range(m):
            vt += (tmpl[k] - mt) * (tmpl[k] - mt)
        if vt <= 0.0:
            continue
        a = 1.0
        b = 0.0
        ok = True
        first = True
        s2 = 0.0
        hdd = 0.0
        for it in range(max_iterations + 1):
            xr = x - d
            if xr - half - 1.0 < 0.0 or xr + half + 1.0 >= w - 1:
                ok = False
                break
            if first:  # photometric start: match the window's mean and spread
                _window_samples(right, xr - half, y, half, strip, win)
                mr = 0.0
                vr = 0.0
                for k in range(m):
                    mr += win[k]
                    vr += win[k] * win[k]
                mr /= m
                vr = vr - m * mr * mr
                if vr <= 0.0:
                    ok = False
                    break
                a = math.sqrt(vt / vr)
                b = mt - a * mr
                first = False
            h00 = 0.0
            h01 = 0.0
            h02 = 0.0
            h11 = 0.0
            h12 = 0.0
            h22 = 0.0
            g0 = 0.0
            g1 = 0.0
            g2 = 0.0
            s2 = 0.0
            k = 0
            for v in range(-half, half + 1):
                _row_samples(right, xr - half - 1.0, y + v, side + 2, strip)
                for c in range(1, side + 1):
                    r = strip[c]
                    rx = 0.5 * (strip[c + 1] - strip[c - 1])
                    e = a * r + b - tmpl[k]
                    j0 = -a * rx  # de/dd
                    j1 = r        # de/da
                    h00 += j0 * j0
                    h01 += j0 * j1
                    h02 += j0
                    h11 += j1 * j1
                    h12 += j1
                    h22 += 1.0
                    g0 += j0 * e
                    g1 += j1 * e
                    g2 += e
                    s2 += e * e
                    k += 1
            # 3x3 symmetric solve by the adjugate
            c00 = h11 * h22 - h12 * h12
            c01 = h02 * h12 - h01 * h22
            c02 = h01 * h12 - h02 * h11
            det = h00 * c00 + h01 * c01 + h02 * c02
            if not det > 0.0:
                ok = False
                break
            hdd = c00 / det
            if it == max_iterations:
                break
            c11 = h00 * h22 - h02 * h02
            c12 = h01 * h02 - h00 * h12
            c22 = h00 * h11 - h01 * h01
            step_d = -(c00 * g0 + c01 * g1 + c02 * g2) / det
            step_a = -(c01 * g0 + c11 * g1 + c12 * g2) / det
            step_b = -(c02 * g0 + c12 * g1 + c22 * g2) / det
            d += step_d
            a += step_a
            b += step_b
            if abs(step_d) < epsilon_px:
                # residual and curvature at the final estimate: one more pass
                xr = x - d
                if xr - half - 1.0 < 0.0 or xr + half + 1.0 >= w - 1:
                    ok = False
                    break
                _window_samples(right, xr - half, y, half, strip, win)
                s2 = 0.0
                for k in range(m):
                    e = a * win[k] + b - tmpl[k]
                    s2 += e * e
                break
        if not ok or not (0.5 <= a <= 2.0) or not abs(d - d0[i]) <= max_change_px:
            continue
        d_out[i] = d
        s_out[i] = math.sqrt(max(s2, 0.0) / (m - 3) * max(hdd, 0.0))
    return d_out, s_out
