"""Ray casting of an analytic scene (numba kernels, pure: numpy/numba/math only).

Primitives live in their own local frames (metres): a box ``|x|<=hx, |y|<=hy, |z|<=hz``, an
elliptic cylinder ``(x/hx)^2+(y/hy)^2<=1, |z|<=hz`` and an ellipsoid with semi-axes ``(hx, hy, hz)``.
Per view the caller gives, for every primitive, the camera centre in local coordinates ``org``
(N, 3) and the matrix ``M`` (N, 3, 3) taking a camera-frame ray direction to local coordinates.
Camera rays are ``d = ((x - cx)/f, (y - cy)/f, 1)`` (not normalised), so the ray parameter ``t`` of
a hit *is* its camera depth Z in metres (rigid transforms preserve t).

Faces: boxes 2*axis + (0 for the -side, 1 for the +side); cylinders 0 mantle, 1 top cap (+z),
2 bottom cap; ellipsoids 0.

Note: numba's on-disk cache keys a kernel on its own source file only; after editing
``_texture_kernels.py`` delete ``casnav/sim/__pycache__/*.nbi`` so these kernels recompile.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from casnav.sim._texture_kernels import albedo

PRIM_BOX = 0
PRIM_CYLINDER = 1
PRIM_ELLIPSOID = 2

NO_HIT = np.inf
MIN_COS_VIEW = 0.05   # grazing views: the footprint stretch is capped at 1/sqrt(this)


@njit(nogil=True, cache=True)
def intersect_box(ox, oy, oz, dx, dy, dz, hx, hy, hz, t_min):
    """Nearest entry t > t_min of the ray o + t d into the box, and its face; (inf, -1) if none."""
    t0 = -np.inf
    t1 = np.inf
    face = -1
    o = (ox, oy, oz)
    d = (dx, dy, dz)
    h = (hx, hy, hz)
    for k in range(3):
        if abs(d[k]) < 1e-12:
            if abs(o[k]) > h[k]:
                return NO_HIT, -1
            continue
        inv = 1.0 / d[k]
        ta = (-h[k] - o[k]) * inv
        tb = (h[k] - o[k]) * inv
        side = 0
        if ta > tb:
            ta, tb = tb, ta
            side = 1
        if ta > t0:
            t0 = ta
            face = 2 * k + side
        if tb < t1:
            t1 = tb
        if t0 > t1:
            return NO_HIT, -1
    if t0 > t_min and face >= 0:
        return t0, face
    return NO_HIT, -1


@njit(nogil=True, cache=True)
def intersect_cylinder(ox, oy, oz, dx, dy, dz, hx, hy, hz, t_min):
    """Nearest hit t > t_min with the capped elliptic cylinder, and its face; (inf, -1) if none."""
    best = NO_HIT
    face = -1
    sx = ox / hx
    sy = oy / hy
    ex = dx / hx
    ey = dy / hy
    a = ex * ex + ey * ey
    if a > 1e-18:
        b = 2.0 * (sx * ex + sy * ey)
        c = sx * sx + sy * sy - 1.0
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            sq = math.sqrt(disc)
            for t in ((-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)):
                if t > t_min and t < best:
                    z = oz + t * dz
                    if abs(z) <= hz:
                        best = t
                        face = 0
                        break
    if abs(dz) > 1e-12:
        for cap in range(2):
            zc = hz if cap == 0 else -hz
            t = (zc - oz) / dz
            if t > t_min and t < best:
                x = sx + t * ex
                y = sy + t * ey
                if x * x + y * y <= 1.0:
                    best = t
                    face = 1 + cap
    return best, face


@njit(nogil=True, cache=True)
def intersect_ellipsoid(ox, oy, oz, dx, dy, dz, hx, hy, hz, t_min):
    """Nearest hit t > t_min with the ellipsoid; (inf, -1) if none."""
    sx = ox / hx
    sy = oy / hy
    sz = oz / hz
    ex = dx / hx
    ey = dy / hy
    ez = dz / hz
    a = ex * ex + ey * ey + ez * ez
    b = 2.0 * (sx * ex + sy * ey + sz * ez)
    c = sx * sx + sy * sy + sz * sz - 1.0
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return NO_HIT, -1
    sq = math.sqrt(disc)
    t = (-b - sq) / (2.0 * a)
    if t > t_min:
        return t, 0
    return NO_HIT, -1


@njit(nogil=True, cache=True)
def intersect(kind, ox, oy, oz, dx, dy, dz, hx, hy, hz, t_min):
    if kind == PRIM_BOX:
        return intersect_box(ox, oy, oz, dx, dy, dz, hx, hy, hz, t_min)
    if kind == PRIM_CYLINDER:
        return intersect_cylinder(ox, oy, oz, dx, dy, dz, hx, hy, hz, t_min)
    return intersect_ellipsoid(ox, oy, oz, dx, dy, dz, hx, hy, hz, t_min)


@njit(nogil=True, cache=True)
def surface_frame(kind, face, x, y, z, hx, hy, hz):
    """Unit local normal (nx, ny, nz) and texture coordinates (u, v) in metres at a local hit point."""
    if kind == PRIM_BOX:
        axis = face // 2
        sign = 1.0 if face % 2 == 1 else -1.0
        if axis == 0:
            return sign, 0.0, 0.0, y, z + hz
        if axis == 1:
            return 0.0, sign, 0.0, x, z + hz
        return 0.0, 0.0, sign, x, y
    if kind == PRIM_CYLINDER:
        if face == 0:
            nx = x / (hx * hx)
            ny = y / (hy * hy)
            n = math.sqrt(nx * nx + ny * ny)
            r = 0.5 * (hx + hy)
            return nx / n, ny / n, 0.0, math.atan2(y, -x) * r, z + hz
        sign = 1.0 if face == 1 else -1.0
        return 0.0, 0.0, sign, x, y
    nx = x / (hx * hx)
    ny = y / (hy * hy)
    nz = z / (hz * hz)
    n = math.sqrt(nx * nx + ny * ny + nz * nz)
    r = 0.5 * (hx + hy)
    return nx / n, ny / n, nz / n, math.atan2(y, -x) * r, z


@njit(nogil=True, cache=True)
def cast_ray(rx, ry, items, i0, i1, kinds, half, org, M, t_min):
    """Nearest primitive along camera ray (rx, ry, 1) among items[i0:i1]: (t, prim, face)."""
    best_t = NO_HIT
    best_p = -1
    best_f = -1
    for j in range(i0, i1):
        p = items[j]
        m = M[p]
        dx = m[0, 0] * rx + m[0, 1] * ry + m[0, 2]
        dy = m[1, 0] * rx + m[1, 1] * ry + m[1, 2]
        dz = m[2, 0] * rx + m[2, 1] * ry + m[2, 2]
        t, f = intersect(kinds[p], org[p, 0], org[p, 1], org[p, 2], dx, dy, dz,
                         half[p, 0], half[p, 1], half[p, 2], t_min)
        if t < best_t:
            best_t = t
            best_p = p
            best_f = f
    return best_t, best_p, best_f


@njit(nogil=True, cache=True)
def shade(rx, ry, t, p, f, kinds, half, org, M, mats, mat_params, light, f_px, ambient, diffuse):
    """Radiance in [0, 1] of the hit (t, p, f) of camera ray (rx, ry, 1): albedo × (ambient + diffuse·cos)."""
    m = M[p]
    dx = m[0, 0] * rx + m[0, 1] * ry + m[0, 2]
    dy = m[1, 0] * rx + m[1, 1] * ry + m[1, 2]
    dz = m[2, 0] * rx + m[2, 1] * ry + m[2, 2]
    x = org[p, 0] + t * dx
    y = org[p, 1] + t * dy
    z = org[p, 2] + t * dz
    nx, ny, nz, u, v = surface_frame(kinds[p], f, x, y, z, half[p, 0], half[p, 1], half[p, 2])
    dn = math.sqrt(dx * dx + dy * dy + dz * dz)
    cos_view = abs(nx * dx + ny * dy + nz * dz) / dn
    # pixel footprint on the surface: the area-equivalent width of the (elongated) oblique footprint
    footprint = t * dn / f_px / math.sqrt(max(cos_view, MIN_COS_VIEW))
    a = albedo(mats[p], mat_params[p], u, v, f, footprint)
    lam = nx * light[p, 0] + ny * light[p, 1] + nz * light[p, 2]
    return a * (ambient + diffuse * max(lam, 0.0))


@njit(nogil=True, cache=True)
def sky(rx, ry, R_wc, horizon, zenith):
    """Sky radiance for camera ray (rx, ry, 1): brighter towards the horizon (world z is up)."""
    wz = R_wc[2, 0] * rx + R_wc[2, 1] * ry + R_wc[2, 2]
    n = math.sqrt(rx * rx + ry * ry + 1.0)
    e = max(0.0, wz / n)
    return horizon + (zenith - horizon) * e


_BOX_EDGES = np.array([[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7],
                       [0, 4], [1, 5], [2, 6], [3, 7]], np.int64)


@njit(nogil=True, cache=True)
def screen_bounds(M, org, half, f_px, cx, cy, t_min):
    """Pixel bounds (x0, x1, y0, y1) of each primitive's local bounding box seen from the camera.

    M: (N, 3, 3) camera->local rotations (so M[i].T is local->camera); org: (N, 3) camera centre in
    local coordinates; half: (N, 3) half-extents, m. The box is clipped at the near plane
    z = t_min, so the bounds are exact for boxes and conservative for cylinders and ellipsoids
    (which fit in their box). A 1 px margin covers sub-pixel rays; x0 > x1 means not visible.
    The box's edges are the module constant ``_BOX_EDGES``, which numba freezes into the code (as
    a default argument it made a new, uncacheable type in every process: 2.5 s of compiling each).
    """
    edges = _BOX_EDGES
    n = M.shape[0]
    out = np.empty((n, 4), np.float64)
    cam = np.empty((8, 3), np.float64)
    for i in range(n):
        m = M[i]
        for c in range(8):
            lx = (half[i, 0] if c & 1 else -half[i, 0]) - org[i, 0]
            ly = (half[i, 1] if c & 2 else -half[i, 1]) - org[i, 1]
            lz = (half[i, 2] if c & 4 else -half[i, 2]) - org[i, 2]
            for k in range(3):
                cam[c, k] = m[0, k] * lx + m[1, k] * ly + m[2, k] * lz
        x0 = np.inf
        x1 = -np.inf
        y0 = np.inf
        y1 = -np.inf
        for c in range(8):
            if cam[c, 2] >= t_min:
                u = cx + f_px * cam[c, 0] / cam[c, 2]
                v = cy + f_px * cam[c, 1] / cam[c, 2]
                x0 = min(x0, u)
                x1 = max(x1, u)
                y0 = min(y0, v)
                y1 = max(y1, v)
        for e in range(edges.shape[0]):
            a = edges[e, 0]
            b = edges[e, 1]
            za = cam[a, 2] - t_min
            zb = cam[b, 2] - t_min
            if (za < 0.0) != (zb < 0.0):
                s = za / (za - zb)
                px = cam[a, 0] + s * (cam[b, 0] - cam[a, 0])
                py = cam[a, 1] + s * (cam[b, 1] - cam[a, 1])
                u = cx + f_px * px / t_min
                v = cy + f_px * py / t_min
                x0 = min(x0, u)
                x1 = max(x1, u)
                y0 = min(y0, v)
                y1 = max(y1, v)
        out[i, 0] = x0 - 1.0
        out[i, 1] = x1 + 1.0
        out[i, 2] = y0 - 1.0
        out[i, 3] = y1 + 1.0
    return out


@njit(nogil=True, cache=True)
def bin_tiles(bounds, tile_px, width, height):
    """Per-tile lists of the primitives whose bounds overlap each tile (CSR: start (T+1,), items)."""
    ntx = (width + tile_px - 1) // tile_px
    nty = (height + tile_px - 1) // tile_px
    n = bounds.shape[0]
    lo = np.empty((n, 4), np.int64)
    counts = np.zeros(ntx * nty + 1, np.int64)
    for i in range(n):
        x0 = max(0.0, bounds[i, 0])
        x1 = min(width - 1.0, bounds[i, 1])
        y0 = max(0.0, bounds[i, 2])
        y1 = min(height - 1.0, bounds[i, 3])
        if not (x0 <= x1 and y0 <= y1):
            lo[i, 0] = 1
            lo[i, 1] = 0
            continue
        lo[i, 0] = int(x0) // tile_px
        lo[i, 1] = int(x1) // tile_px
        lo[i, 2] = int(y0) // tile_px
        lo[i, 3] = int(y1) // tile_px
        for ty in range(lo[i, 2], lo[i, 3] + 1):
            for tx in range(lo[i, 0], lo[i, 1] + 1):
                counts[ty * ntx + tx + 1] += 1
    start = np.cumsum(counts)
    fill = start[:-1].copy()
    items = np.empty(start[-1], np.int64)
    for i in range(n):
        if lo[i, 0] > lo[i, 1]:
            continue
        for ty in range(lo[i, 2], lo[i, 3] + 1):
            for tx in range(lo[i, 0], lo[i, 1] + 1):
                k = ty * ntx + tx
                items[fill[k]] = i
                fill[k] += 1
    return start, items


@njit(nogil=True, cache=True)
def render_view(width, height, f_px, cx, cy, supersample, tile_px, start, items, kinds, half, org, M,
                mats, mat_params, light, mover_ids, R_wc, ambient, diffuse, sky_horizon, sky_zenith,
                t_min):
    """Render one view.

    Returns radiance (H, W) float32 in [0, 1] (mean of supersample² rays per pixel), depth_m
    (H, W) float32 camera Z of the pixel-centre ray (inf = sky) and ids (H, W) uint16 (mover id
    of the primitive the pixel-centre ray hits, 0 = static or sky).
    """
    img = np.empty((height, width), np.float32)
    depth = np.empty((height, width), np.float32)
    ids = np.zeros((height, width), np.uint16)
    ntx = (width + tile_px - 1) // tile_px
    nty = (height + tile_px - 1) // tile_px
    ss = supersample
    inv_n = 1.0 / (ss * ss)
    for ty in range(nty):
        for tx in range(ntx):
            k = ty * ntx + tx
            i0 = start[k]
            i1 = start[k + 1]
            for y in range(ty * tile_px, min(height, (ty + 1) * tile_px)):
                for x in range(tx * tile_px, min(width, (tx + 1) * tile_px)):
                    rc_x = (x - cx) / f_px
                    rc_y = (y - cy) / f_px
                    t, p, f = cast_ray(rc_x, rc_y, items, i0, i1, kinds, half, org, M, t_min)
                    if p >= 0:
                        depth[y, x] = t
                        ids[y, x] = mover_ids[p]
                    else:
                        depth[y, x] = np.inf
                    if ss == 1:
                        if p >= 0:
                            img[y, x] = shade(rc_x, rc_y, t, p, f, kinds, half, org, M, mats,
                                              mat_params, light, f_px, ambient, diffuse)
                        else:
                            img[y, x] = sky(rc_x, rc_y, R_wc, sky_horizon, sky_zenith)
                        continue
                    acc = 0.0
                    for sy in range(ss):
                        for sx in range(ss):
                            rx = (x - 0.5 + (sx + 0.5) / ss - cx) / f_px
                            ry = (y - 0.5 + (sy + 0.5) / ss - cy) / f_px
                            t2, p2, f2 = cast_ray(rx, ry, items, i0, i1, kinds, half, org, M, t_min)
                            if p2 >= 0:
                                acc += shade(rx, ry, t2, p2, f2, kinds, half, org, M, mats,
                                             mat_params, light, f_px, ambient, diffuse)
                            else:
                                acc += sky(rx, ry, R_wc, sky_horizon, sky_zenith)
                    img[y, x] = acc * inv_n
    return img, depth, ids
