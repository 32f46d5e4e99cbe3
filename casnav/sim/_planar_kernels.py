"""numba kernel of the planar renderer (``casnav.sim.planar``): one textured rectangle drawn into a
z-buffered view. Pure: imports only numpy, numba and math."""

from __future__ import annotations

import math

from numba import njit


@njit(nogil=True, cache=True, inline="always")
def _bilinear(tex, level, su, sv):
    """Bilinear sample of tex[level] (L, th, tw) at texel coordinates (su, sv), wrapping around."""
    th, tw = tex.shape[1], tex.shape[2]
    fu = math.floor(su)
    fv = math.floor(sv)
    wu = su - fu
    wv = sv - fv
    i0 = int(fu) % tw
    j0 = int(fv) % th
    i1 = (i0 + 1) % tw
    j1 = (j0 + 1) % th
    return ((1.0 - wv) * ((1.0 - wu) * tex[level, j0, i0] + wu * tex[level, j0, i1])
            + wv * ((1.0 - wu) * tex[level, j1, i0] + wu * tex[level, j1, i1]))


@njit(nogil=True, cache=True)
def draw_quad(rad, zbuf, ids, R_wc, centre, f, cx, cy, x0, y0, x1, y1, qc, qu, qv, tex, tile_m, shade, mover,
              near_m):
    """Draw the rectangle qc ± a·qu ± b·qv (|a|, |b| <= 1; world m) into the pixels x0 <= x < x1,
    y0 <= y < y1 of rad (H, W) float32 radiance, zbuf (H, W) float64 camera Z m and ids (H, W)
    uint16, where its intersection with the pixel-centre ray of a camera at ``centre`` (3,) world,
    rotation R_wc (3, 3) camera -> world, intrinsics f, cx, cy px, is nearer than zbuf and
    than near_m; times ``shade``.

    Texture: tex (L, th, tw) float32, level k blurred as 2^k times coarser (a mip pyramid kept at
    full size), tiled every tile_m metres along both axes, v downwards from the top edge (b = 1),
    bilinear with wrap-around. The level follows the pixel's footprint on the quad, texels per
    pixel ρ = tw · range / (tile_m · f · |cos incidence|), blended between the two levels around
    log2 ρ (trilinear), so that far and grazing surfaces do not alias."""
    nl, th, tw = tex.shape
    nx = qu[1] * qv[2] - qu[2] * qv[1]
    ny = qu[2] * qv[0] - qu[0] * qv[2]
    nz = qu[0] * qv[1] - qu[1] * qv[0]
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    num = nx * (qc[0] - centre[0]) + ny * (qc[1] - centre[1]) + nz * (qc[2] - centre[2])
    uu = qu[0] * qu[0] + qu[1] * qu[1] + qu[2] * qu[2]
    vv = qv[0] * qv[0] + qv[1] * qv[1] + qv[2] * qv[2]
    su_scale = math.sqrt(uu) / tile_m * tw
    sv_scale = math.sqrt(vv) / tile_m * th
    for y in range(y0, y1):
        cyv = (y - cy) / f
        for x in range(x0, x1):
            cxv = (x - cx) / f
            dx = R_wc[0, 0] * cxv + R_wc[0, 1] * cyv + R_wc[0, 2]
            dy = R_wc[1, 0] * cxv + R_wc[1, 1] * cyv + R_wc[1, 2]
            dz = R_wc[2, 0] * cxv + R_wc[2, 1] * cyv + R_wc[2, 2]
            den = nx * dx + ny * dy + nz * dz
            if den == 0.0:
                continue
            t = num / den  # camera Z: the ray's camera-frame z component is 1
            if not (t > near_m and t < zbuf[y, x]):
                continue
            px = centre[0] + dx * t - qc[0]
            py = centre[1] + dy * t - qc[1]
            pz = centre[2] + dz * t - qc[2]
            a = (px * qu[0] + py * qu[1] + pz * qu[2]) / uu
            b = (px * qv[0] + py * qv[1] + pz * qv[2]) / vv
            if abs(a) > 1.0 or abs(b) > 1.0:
                continue
            dn = math.sqrt(dx * dx + dy * dy + dz * dz)
            rho = tw * t * dn * dn * nn / (tile_m * f * abs(den))  # range t·|d| over |cos| = |den| / (|n| |d|)
            lv = math.log2(rho) if rho > 1.0 else 0.0
            k = min(int(lv), nl - 1)
            w1 = min(lv - k, 1.0) if k < nl - 1 else 0.0
            su = (a + 1.0) * su_scale
            sv = (1.0 - b) * sv_scale
            val = _bilinear(tex, k, su, sv)
            if w1 > 0.0:
                val = (1.0 - w1) * val + w1 * _bilinear(tex, k + 1, su, sv)
            zbuf[y, x] = t
            rad[y, x] = val * shade
            ids[y, x] = mover
