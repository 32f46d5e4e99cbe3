"""numba kernels of the KLT tracker: structure tensors at points and the localisation
covariance they imply, the image noise estimate, depth sampling at the tracks. Pure: imports
only numpy, numba and math."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


GRADIENT_SCALE_SQ = 0.25  # (1/2)²: the central difference is half the difference of the two neighbours


@njit(nogil=True, cache=True)
def structure_tensors(img, pts, half):
    """(N, 3) float64 (gxx, gxy, gyy): sums over the (2·half+1)² window around each rounded point
    of the products of central-difference gradients of img (H, W) uint8. Window
    pixels whose difference stencil leaves the image are skipped.

    The sums are taken on the integer differences and scaled once: every product of two half
    differences is a multiple of 1/4 and every partial sum far below 2^50, so this is exactly the
    float sum of the products, in any order. The image is read at unsigned flat offsets, which
    numba indexes without its negative-index wraparound, so that LLVM vectorises the row loop
    (3x faster at 9x9 windows)."""
    h, w = img.shape
    n = pts.shape[0]
    out = np.zeros((n, 3))
    flat = np.ascontiguousarray(img).reshape(-1)  # (a copy only if img is not contiguous)
    one = np.uint64(1)
    stride = np.uint64(w)
    for i in range(n):
        cx = int(math.floor(pts[i, 0] + 0.5))
        cy = int(math.floor(pts[i, 1] + 0.5))
        x0 = max(cx - half, 1)
        x1 = min(cx + half, w - 2)
        if x1 < x0:  # (the window is left or right of the image; the offsets below must not wrap)
            continue
        a = 0
        b = 0
        c = 0
        for y in range(max(cy - half, 1), min(cy + half, h - 2) + 1):
            for o in range(np.uint64(y * w + x0), np.uint64(y * w + x1 + 1)):
                gx = np.int32(flat[o + one]) - np.int32(flat[o - one])
                gy = np.int32(flat[o + stride]) - np.int32(flat[o - stride])
                a += gx * gx
                b += gx * gy
                c += gy * gy
        out[i, 0] = a * GRADIENT_SCALE_SQ
        out[i, 1] = b * GRADIENT_SCALE_SQ
        out[i, 2] = c * GRADIENT_SCALE_SQ
    return out


@njit(nogil=True, cache=True)
def localisation_covariance(g, sigma_px, max_anisotropy):
    """(N, 3) (cxx, cxy, cyy) px² = sigma_px² · λ_max · G⁻¹ for structure tensors g (N, 3).

    The best-textured direction of a point gets sigma_px; a direction with λ times less texture
    gets sqrt(λ_max/λ) times more (the shape of the Cramér–Rao bound of a KLT window), capped at
    ``max_anisotropy`` (ratio of eigenvalues). Untextured windows get sigma_px²·max_anisotropy·I.
    """
    n = g.shape[0]
    out = np.empty((n, 3))
    s2 = sigma_px * sigma_px
    for i in range(n):
        a = g[i, 0]
        b = g[i, 1]
        c = g[i, 2]
        tr = a + c
        det = a * c - b * b
        disc = math.sqrt(max(0.25 * tr * tr - det, 0.0))
        l1 = 0.5 * tr + disc
        l2 = 0.5 * tr - disc
        if l1 <= 0.0:
            out[i, 0] = s2 * max_anisotropy
            out[i, 1] = 0.0
            out[i, 2] = s2 * max_anisotropy
            continue
        l2 = max(l2, l1 / max_anisotropy)
        # eigenvector of l1
        if abs(b) > 1e-12 * tr:
            vx = l1 - c
            vy = b
        elif a >= c:
            vx = 1.0
            vy = 0.0
        else:
            vx = 0.0
            vy = 1.0
        nv = math.sqrt(vx * vx + vy * vy)
        vx /= nv
        vy /= nv
        # C = s2 (v v^T · 1 + u u^T · l1/l2), u ⟂ v
        r = l1 / l2
        out[i, 0] = s2 * (vx * vx + vy * vy * r)
        out[i, 1] = s2 * (vx * vy - vx * vy * r)
        out[i, 2] = s2 * (vy * vy + vx * vx * r)
    return out


@njit(nogil=True, cache=True)
def edge_normals(disp, pts, radius, min_disparity, thin_px):
    """Occluding-contour geometry around points on depth edges.

    disp: (H, W) float32 disparity px, NaN = invalid (taken as far). pts: (N, 2) px.
    In the (2·radius+1)² window around each rounded point, pixels are split at the midpoint of
    the nearest and farthest disparity. Returns normal (N, 2) unit vector from the far side to
    the near side (NaN if the window has one side only), d_near (N,) the mean disparity of the
    near side, px (NaN if no valid disparity), and d_far_thin (N,): the mean valid disparity of
    the far side (at least min_disparity), px, where the near side is a thin structure: walking
    from the point along the normal (unit steps, rounded), the near pixels met within 2·radius
    steps form a run shorter than thin_px (a run reaching the image border counts as long);
    NaN elsewhere, or without a far valid pixel, or with thin_px <= 0.
    """
    h, w = disp.shape
    n = pts.shape[0]
    normal = np.full((n, 2), np.nan)
    d_near = np.full(n, np.nan)
    d_far_thin = np.full(n, np.nan)
    flat = np.ascontiguousarray(disp).reshape(-1)  # (read at unsigned offsets: no negative-index wraparound)
    for i in range(n):
        cx = int(math.floor(pts[i, 0] + 0.5))
        cy = int(math.floor(pts[i, 1] + 0.5))
        x0 = max(cx - radius, 0)
        x1 = min(cx + radius + 1, w)
        y0 = max(cy - radius, 0)
        y1 = min(cy + radius + 1, h)
        if x1 <= x0 or y1 <= y0:  # (the window misses the image: no valid disparity)
            continue
        hi = -np.inf
        lo = np.inf
        for y in range(y0, y1):
            for o in range(np.uint64(y * w + x0), np.uint64(y * w + x1)):
                v = flat[o]
                if v == v:
                    if v > hi:
                        hi = v
                    if v < lo:
                        lo = v
        if hi == -np.inf:
            continue
        if lo < min_disparity:
            lo = min_disparity
        mid = 0.5 * (hi + lo)
        nx = 0.0
        ny = 0.0
        nn = 0
        fx = 0.0
        fy = 0.0
        nf = 0
        s = 0.0
        sf = 0.0
        nfv = 0
        for y in range(y0, y1):
            base = np.uint64(y * w)
            for x in range(x0, x1):
                v = flat[base + np.uint64(x)]
                if v == v and (v > mid or hi == lo):
                    nx += x
                    ny += y
                    nn += 1
                    s += v
                else:
                    fx += x
                    fy += y
                    nf += 1
                    if v == v:
                        sf += v
                        nfv += 1
        if nn == 0:
            continue
        d_near[i] = s / nn
        if nf == 0:
            continue
        vx = nx / nn - fx / nf
        vy = ny / nn - fy / nf
        norm = math.sqrt(vx * vx + vy * vy)
        if norm > 0.0:
            vx /= norm
            vy /= norm
            normal[i, 0] = vx
            normal[i, 1] = vy
            if thin_px > 0 and nfv > 0 and _near_run(disp, cx, cy, vx, vy, mid, radius, thin_px) < thin_px:
                d_far_thin[i] = max(sf / nfv, min_disparity)
    return normal, d_near, d_far_thin


@njit(nogil=True, cache=True)
def _near_run(disp, cx, cy, vx, vy, mid, radius, limit):
    """Length (steps) of the run of near pixels (disparity > mid) met walking from (cx, cy) along
    the unit vector (vx, vy), the first of them within 2·radius steps; 0 if none is met there,
    a large number if the run reaches the image border; ``limit`` if it reaches ``limit`` steps
    (the walk stops there: a run that long is no thin structure, however long it goes on)."""
    h, w = disp.shape
    run = 0
    k = 0
    while True:
        x = int(math.floor(cx + k * vx + 0.5))
        y = int(math.floor(cy + k * vy + 0.5))
        if not (0 <= x < w and 0 <= y < h):
            return run + w + h if run > 0 else 0
        v = disp[y, x]
        if v == v and v > mid:
            run += 1
            if run >= limit:
                return run
        elif run > 0 or k >= 2 * radius:
            return run
        k += 1


@njit(nogil=True, cache=True)
def bilinear_disparity(disp, conf, pts, min_confidence, max_spread, min_disparity):
    """(N,) disparity bilinearly interpolated at pts (N, 2) px from disp (H, W) float32 (NaN =
    invalid); NaN where a 2×2 neighbour is invalid, outside the image, below ``min_confidence``
    in conf (H, W), where the neighbours' range exceeds ``max_spread`` or the value is below
    ``min_disparity``."""
    h, w = disp.shape
    n = pts.shape[0]
    out = np.full(n, np.nan, np.float32)
    for i in range(n):
        x = pts[i, 0]
        y = pts[i, 1]
        x0 = int(math.floor(x))
        y0 = int(math.floor(y))
        if x0 < 0 or y0 < 0 or x0 >= w - 1 or y0 >= h - 1:
            continue
        a = disp[y0, x0]
        b = disp[y0, x0 + 1]
        c = disp[y0 + 1, x0]
        d = disp[y0 + 1, x0 + 1]
        if not (a == a and b == b and c == c and d == d):
            continue
        if min_confidence > 0.0 and (conf[y0, x0] < min_confidence or conf[y0, x0 + 1] < min_confidence
                                     or conf[y0 + 1, x0] < min_confidence
                                     or conf[y0 + 1, x0 + 1] < min_confidence):
            continue
        if max(max(a, b), max(c, d)) - min(min(a, b), min(c, d)) > max_spread:
            continue
        fx = x - x0
        fy = y - y0
        v = a * (1 - fx) * (1 - fy) + b * fx * (1 - fy) + c * (1 - fx) * fy + d * fx * fy
        if v >= min_disparity:
            out[i] = v
    return out


@njit(nogil=True, cache=True)
def window_disparity_range(disp, pts, radius):
    """Per point, over the (2·radius+1)² window around its rounded position in disp (H, W)
    float32 px (NaN = invalid): (hi (N,), lo (N,), invalid (N,) bool) = largest and
    smallest valid disparity (NaN if none) and whether any window pixel is invalid or outside the
    image. The window is cut to the image first (a cut window is invalid) and its rows read at
    unsigned offsets (no per-pixel bounds test, no negative-index wraparound: 1.8x faster)."""
    h, w = disp.shape
    n = pts.shape[0]
    hi = np.full(n, np.nan)
    lo = np.full(n, np.nan)
    bad = np.zeros(n, np.bool_)
    flat = np.ascontiguousarray(disp).reshape(-1)  # (a copy only if disp is not contiguous)
    for i in range(n):
        cx = int(math.floor(pts[i, 0] + 0.5))
        cy = int(math.floor(pts[i, 1] + 0.5))
        x0 = max(cx - radius, 0)
        x1 = min(cx + radius + 1, w)
        y0 = max(cy - radius, 0)
        y1 = min(cy + radius + 1, h)
        invalid = x0 != cx - radius or x1 != cx + radius + 1 or y0 != cy - radius or y1 != cy + radius + 1
        a = -np.inf
        b = np.inf
        if x0 < x1:  # (else the window is left or right of the image; the offsets must not wrap)
            for y in range(y0, y1):
                for o in range(np.uint64(y * w + x0), np.uint64(y * w + x1)):
                    v = flat[o]
                    invalid |= v != v
                    if v > a:
                        a = v
                    if v < b:
                        b = v
        bad[i] = invalid
        if a > -np.inf:
            hi[i] = a
            lo[i] = b
    return hi, lo, bad


@njit(nogil=True, cache=True, inline="always")
def _vertical_second_differences(flat, start, stride, count, out):
    """out[k] = I[above] + I[below] - 2·I (int64) of the ``count`` pixels of a (flat, uint8)
    image from flat offset ``start`` on (uint64), rows ``stride`` (uint64) apart."""
    for k in range(np.uint64(0), np.uint64(count)):
        o = start + k
        out[k] = np.int64(flat[o - stride]) + np.int64(flat[o + stride]) - 2 * np.int64(flat[o])


@njit(nogil=True, cache=True)
def laplacian_difference_mean_abs(img):
    """Mean over the interior pixels of img (H, W) uint8 (H, W >= 3) of |I * M|,
    M the Laplacian-difference mask [[1, -2, 1], [-2, 4, -2], [1, -2, 1]] (Immerkær 1996), which
    cancels smooth structure so that what remains is noise. Exact integer sums. M is separable
    ([1, -2, 1] down times [1, -2, 1] across): each row's vertical second differences first,
    then their horizontal ones, both along the row at unsigned offsets (numba then skips its
    negative-index wraparound and LLVM vectorises the loops)."""
    h, w = img.shape
    flat = np.ascontiguousarray(img).reshape(-1)  # (a copy only if img is not contiguous)
    second = np.empty(w, np.int64)
    one = np.uint64(1)
    two = np.uint64(2)
    total = 0
    for y in range(1, h - 1):
        _vertical_second_differences(flat, np.uint64(y * w), np.uint64(w), w, second)
        for k in range(np.uint64(0), np.uint64(w - 2)):
            total += abs(second[k] + second[k + two] - 2 * second[k + one])
    return total / ((h - 2) * (w - 2))


@njit(nogil=True, cache=True)
def laplacian_block_mean_abs(img, block):
    """(H', W') float64: the mean of |I * M| (M as in ``laplacian_difference_mean_abs``) over
    each block × block tile of the interior of img (H, W) uint8, tiles from pixel
    (1, 1) on, H' = (H - 2) // block rows and W' = (W - 2) // block columns of them (a partial
    tile at the right or bottom is left out). Exact integer sums.

    As in ``laplacian_difference_mean_abs``, each image row's vertical second differences
    first, then their horizontal ones; the |responses| add up per column over a tile row, and
    the columns per tile at its end. Every loop runs along a row at unsigned offsets (3x faster
    than the direct 3x3 stencil with a per-tile sum at each row)."""
    h, w = img.shape
    by = (h - 2) // block
    bx = (w - 2) // block
    n = bx * block
    sums = np.zeros((by, bx), np.int64)
    second = np.empty(n + 2, np.int64)  # one row's vertical second differences, columns 0 .. n + 1
    column = np.zeros(n, np.int64)  # |response| summed down the current tile row, columns 1 .. n
    flat = np.ascontiguousarray(img).reshape(-1)  # (a copy only if img is not contiguous)
    one = np.uint64(1)
    two = np.uint64(2)
    for y in range(1, 1 + by * block):
        _vertical_second_differences(flat, np.uint64(y * w), np.uint64(w), n + 2, second)
        for k in range(np.uint64(0), np.uint64(n)):
            column[k] += abs(second[k] + second[k + two] - 2 * second[k + one])
        if y % block == 0:  # the tile row's last image row
            row = sums[y // block - 1]
            for j in range(bx):
                row[j] = column[j * block:(j + 1) * block].sum()
            column[:] = 0
    return sums / float(block * block)


@njit(nogil=True, cache=True)
def quantile_linear(values, q):
    """The q-quantile (0 <= q <= 1) of values (N,) float64, N >= 1, none NaN, as np.quantile's
    default ("linear") method gives it, step for step: virtual index (N - 1)·q between the
    sorted values a (at its floor) and b (above it), gamma its fraction, a + (b - a)·gamma below
    gamma 0.5 and b - (b - a)·(1 - gamma) from it on (numpy's _lerp)."""
    v = np.sort(values)
    n = v.size
    virtual = (n - 1) * q
    if virtual >= n - 1:
        return v[n - 1]
    lo = math.floor(virtual)
    gamma = virtual - lo
    a = v[lo]
    b = v[lo + 1]
    diff = b - a
    if gamma >= 0.5:
        return b - diff * (1.0 - gamma)
    return a + diff * gamma


@njit(nogil=True, cache=True)
def free_mask(h, w, xi, yi, element, border):
    """(H, W) uint8: 0 within the structuring element ``element`` ((2r+1, 2r+1) uint8, non-zero =
    part of it) around each taken pixel (xi[i], yi[i]) (int, inside the image) and within
    ``border`` px of the image edge, 255 elsewhere: what ``cv2.dilate`` of the taken pixels by
    ``element``, inverted, gives (each taken pixel stamps the reflected element; pixels beyond
    the image take no part), at the cost of the stamps instead of a pass over the image."""
    mask = np.full((h, w), 255, np.uint8)
    r = element.shape[0] // 2
    for i in range(xi.shape[0]):
        x, y = xi[i], yi[i]
        for dy in range(-r, r + 1):
            yy = y - dy
            if yy < 0 or yy >= h:
                continue
            row = mask[yy]
            el = element[dy + r]
            for dx in range(-r, r + 1):
                xx = x - dx
                if 0 <= xx < w and el[dx + r] != 0:
                    row[xx] = 0
    b = min(border, h, w)
    for y in range(h):
        if y < b or y >= h - b:
            mask[y, :] = 0
        else:
            mask[y, :b] = 0
            mask[y, w - b:] = 0
    return mask


# kept corners per grid cell of side floor(min_distance): the corners of one cell are pairwise
# >= min_distance apart while their coordinates differ by less than that, so at most 4 fit
_CELL_CAPACITY = 8


@njit(nogil=True, cache=True, inline="always")
def _row_max3(row, out):
    """out[x] = max(row[x-1], row[x], row[x+1]) for interior x (ends: their own value)."""
    w = row.size
    if w == 0:
        return
    out[0] = row[0]
    out[w - 1] = row[w - 1]
    for x in range(1, w - 1):
        out[x] = max(max(row[x - 1], row[x]), row[x + 1])


@njit(nogil=True, cache=True)
def select_corners(score, mask, max_corners, quality, min_distance):
    """Shi–Tomasi corner selection as OpenCV's ``goodFeaturesToTrack`` does it on its
    ``cornerMinEigenVal`` map: interior pixels where mask (H, W) uint8 is non-zero whose score
    (H, W) float32 exceeds ``quality`` × the best score inside the mask and is the maximum of
    its 3×3 neighbourhood, strongest first (equal scores: the later pixel in row-major order
    first, as OpenCV orders them), each kept only if no stronger kept corner lies closer than
    ``min_distance`` px; at most ``max_corners``. Returns (M, 2) float32 (x, y) px."""
    h, w = score.shape
    # the best masked score, taken on the scores' bit patterns as int32: for float32 >= 0 their
    # order is the same, and a negative score (a zero eigenvalue's rounding) loses to 0 either
    # way; an integer maximum vectorises, a float one (NaN rules) does not (86 -> 6 us at 320x240)
    bits = np.ascontiguousarray(score).view(np.int32)
    best_bits = np.int32(0)
    for y in range(h):
        r, m = bits[y], mask[y]
        row_best = np.int32(0)
        for x in range(w):
            row_best = max(row_best, r[x] if m[x] != 0 else np.int32(0))
        best_bits = max(best_bits, row_best)
    best = np.array([best_bits], np.int32).view(np.float32)[0]
    thresh = np.float64(best) * quality
    # candidates: masked interior pixels above the threshold that no 3x3 neighbour exceeds (the
    # 3x3 maximum taken separably, rows through a ring of three row maxima: branch-free loops)
    flag = np.zeros(-(-(h * w) // 8) * 8, np.uint8)  # (row-major, padded to whole 8-byte words)
    ring = np.empty((3, w), np.float32)
    n = 0
    for y in range(min(h, 2)):
        _row_max3(score[y], ring[y])
    for y in range(1, h - 1):
        _row_max3(score[y + 1], ring[(y + 1) % 3])
        a, b, c = ring[(y - 1) % 3], ring[y % 3], ring[(y + 1) % 3]
        r, mr, f = score[y], mask[y], flag[y * w:(y + 1) * w]
        for x in range(1, w - 1):
            ok = (mr[x] != 0) & (np.float64(r[x]) > thresh) & (r[x] >= max(max(a[x], b[x]), c[x]))
            f[x] = ok
            n += ok
    # strongest first, equal scores the later pixel first: one int64 key per candidate, its score's
    # bits (> 0, ordered as the scores) above its row-major index, sorted once (the keys are
    # unique, so any sort gives that order); the sparse flags are found 8 bytes at a time
    keys = np.empty(n, np.int64)
    sb = bits.reshape(-1)
    words = flag.view(np.uint64)
    n = 0
    for i in range(words.size):
        if words[i] != 0:
            for p in range(8 * i, 8 * i + 8):
                if flag[p]:
                    keys[n] = (np.int64(sb[p]) << 32) | p
                    n += 1
    keys.sort()
    cell = max(1, int(math.floor(min_distance)))
    gh = (h + cell - 1) // cell
    gw = (w + cell - 1) // cell
    count = np.zeros((gh, gw), np.int64)
    items = np.empty((gh, gw, _CELL_CAPACITY), np.int64)
    md2 = min_distance * min_distance
    out = np.empty((min(max_corners, n), 2), np.float32)
    m = 0
    for k in range(n - 1, -1, -1):
        if m >= max_corners:
            break
        p = keys[k] & 0xFFFFFFFF
        x = p % w
        y = p // w
        gx = x // cell
        gy = y // cell
        good = True
        for yy in range(max(gy - 1, 0), min(gy + 2, gh)):
            for xx in range(max(gx - 1, 0), min(gx + 2, gw)):
                for q in range(count[yy, xx]):
                    j = items[yy, xx, q]
                    ddx = float(j % w - x)
                    ddy = float(j // w - y)
                    if ddx * ddx + ddy * ddy < md2:
                        good = False
        if not good:
            continue
        items[gy, gx, count[gy, gx]] = p
        count[gy, gx] += 1
        out[m, 0] = x
        out[m, 1] = y
        m += 1
    return out[:m]


@njit(nogil=True, cache=True)
def patch_means(integral, pts, side):
    """(N,) float64 mean of an image over the side-wide square (int, px) whose corner is side // 2
    px above and left of each rounded point pts (N, 2) px (rounded half to even, as np.rint),
    cut to the image; ``integral``: the image's (H+1, W+1) ``cv2.integral``. An empty cut
    (a point far outside) gives its sum over area 1, i.e. 0."""
    h = integral.shape[0] - 1
    w = integral.shape[1] - 1
    r0 = side // 2
    n = pts.shape[0]
    out = np.empty(n)
    for i in range(n):
        cx = int(np.rint(pts[i, 0]))
        cy = int(np.rint(pts[i, 1]))
        x0 = min(max(cx - r0, 0), w)
        x1 = min(max(cx - r0 + side, 0), w)
        y0 = min(max(cy - r0, 0), h)
        y1 = min(max(cy - r0 + side, 0), h)
        area = max((x1 - x0) * (y1 - y0), 1)
        s = integral[y1, x1] - integral[y0, x1] - integral[y1, x0] + integral[y0, x0]
        out[i] = float(s) / float(area)
    return out


@njit(nogil=True, cache=True)
def usable_patch_ratios(prev_integral, integral, prev_pts, pts, side, dark, bright):
    """(M,) float64 ratios a / b of the patch means (``patch_means``, ``side`` px) of the previous
    image at prev_pts (N, 2) px (a, from its integral prev_integral) and of this one at pts (N, 2)
    px (b, from integral), in point order, over the M points where both lie strictly between
    ``dark`` and ``bright`` (gray levels)."""
    a = patch_means(prev_integral, prev_pts, side)
    b = patch_means(integral, pts, side)
    out = np.empty(a.size)
    m = 0
    for i in range(a.size):
        if a[i] > dark and b[i] > dark and a[i] < bright and b[i] < bright:
            out[m] = a[i] / b[i]
            m += 1
    return out[:m]


@njit(nogil=True, cache=True)
def kept_shifted(a, rows, step, fill):
    """(K, M) array of a's dtype: the rows ``rows`` (K,) int64 of a (N, M), C-contiguous, each
    moved ``step`` elements to the left, the last ``step`` elements = ``fill`` (a scalar of a's
    dtype): ``a[rows]`` shifted one window frame on when a row holds a track's frames of
    ``step`` values each (``TrackWindow.advance``)."""
    m = a.shape[1]
    out = np.empty((rows.shape[0], m), a.dtype)
    for i in range(rows.shape[0]):
        src = a[rows[i]]
        dst = out[i]
        for j in range(m - step):
            dst[j] = src[j + step]
        for j in range(m - step, m):
            dst[j] = fill
    return out
