"""numba kernel of the dense object mask: 4-connected region growing through depth-consistent
pixels. Pure: imports only numpy and numba."""

import numpy as np
from numba import njit


@njit(nogil=True, cache=True)
def grow_region(depth_m, blocked, labels, seeds_yx, label, z_lo, z_hi, step_abs_m, step_rel,
                x0, y0, x1, y1, step_z2_per_m=0.0):
    """Label, with ``label``, every pixel 4-connected to a seed through pixels that are inside the
    window [x0, x1) x [y0, y1), not blocked, not yet labelled, have a finite depth in [z_lo, z_hi]
    and differ from the neighbour they were reached from by at most step_abs_m + step_rel * depth,
    or step_z2_per_m * depth² when that is larger (a disparity step, Δz = z²·Δd/(f·B)).

    depth_m: (H, W) float32, metres, NaN = invalid.  blocked: (H, W) bool.
    labels: (H, W) uint16, modified in place (0 = free).  seeds_yx: (K, 2) int64 (row, col).
    Returns the number of pixels labelled.
    """
    h, w = depth_m.shape
    x0 = max(x0, 0)
    y0 = max(y0, 0)
    x1 = min(x1, w)
    y1 = min(y1, h)
    if x1 <= x0 or y1 <= y0:
        return 0
    n_max = (x1 - x0) * (y1 - y0)
    qy = np.empty(n_max, np.int64)
    qx = np.empty(n_max, np.int64)
    tail = 0
    for k in range(seeds_yx.shape[0]):
        y = seeds_yx[k, 0]
        x = seeds_yx[k, 1]
        if y < y0 or y >= y1 or x < x0 or x >= x1:
            continue
        if labels[y, x] != 0 or blocked[y, x]:
            continue
        z = depth_m[y, x]
        if not (z >= z_lo and z <= z_hi):  # also rejects NaN
            continue
        labels[y, x] = label
        qy[tail] = y
        qx[tail] = x
        tail += 1
    head = 0
    dys = (-1, 1, 0, 0)
    dxs = (0, 0, -1, 1)
    while head < tail:
        y = qy[head]
        x = qx[head]
        head += 1
        z = depth_m[y, x]
        tol = max(step_abs_m + step_rel * z, step_z2_per_m * z * z)
        for d in range(4):
            ny = y + dys[d]
            nx = x + dxs[d]
            if ny < y0 or ny >= y1 or nx < x0 or nx >= x1:
                continue
            if labels[ny, nx] != 0 or blocked[ny, nx]:
                continue
            zn = depth_m[ny, nx]
            if not (zn >= z_lo and zn <= z_hi):
                continue
            if abs(zn - z) > tol:
                continue
            labels[ny, nx] = label
            qy[tail] = ny
            qx[tail] = nx
            tail += 1
    return tail


ROW_AVERAGE_HALF_PX = 2  # ground_gradient: the row average spans 2·2 + 1 pixels (cv2.blur (5, 1))


@njit(nogil=True, cache=True)
def ground_gradient(disparity_px, dy, thresh, out):
    """out (H, W) bool: pixels whose disparity grows downwards by at least ``thresh`` px per row
    over ``dy`` rows both above and below them (``mask.ground_like``'s test, same arithmetic).

    disparity_px: (H, W) float32 px, NaN/inf = invalid. The disparity is first averaged along rows
    only (so that the rows of an object next to the ground stay clean) over 5 pixels (invalid ones
    left out, borders replicated; the sum in float64 scaled by 1/5 and
    rounded to float32, then divided by the likewise scaled count, as cv2.blur of the filled map
    over cv2.blur of the validity does); the gradient over the rows above (below) a pixel is
    undefined in the top (bottom) ``dy`` rows and where a disparity is missing, and counts as
    the other one's where only one is defined. thresh: float32 px per row."""
    h, w = disparity_px.shape
    r = ROW_AVERAGE_HALF_PX
    scale = 1.0 / (2 * r + 1)
    smooth = np.empty((h, w), np.float32)
    nan = np.float32(np.nan)
    eps = np.float32(1e-6)
    # one row, borders replicated, as float64 with invalid pixels 0 (and their validity 1 / 0):
    # summing all 5 taps in order then equals summing the valid ones (up to the sign of a zero
    # sum, which no comparison below sees), without a branch per tap
    val = np.empty(w + 2 * r)
    valid = np.empty(w + 2 * r)
    for y in range(h):
        row = disparity_px[y]
        for i in range(w + 2 * r):
            v = row[min(max(i - r, 0), w - 1)]
            ok = np.isfinite(v)
            val[i] = v if ok else 0.0
            valid[i] = 1.0 if ok else 0.0
        for x in range(w):
            s = 0.0
            c = 0.0
            for k in range(2 * r + 1):
                s += val[x + k]
                c += valid[x + k]
            den = np.float32(c * scale)
            smooth[y, x] = np.float32(s * scale) / max(den, eps) if den > 0 else nan
    fdy = np.float32(dy)
    for y in range(h):
        has_up = y >= dy
        has_down = y + dy < h
        cur = smooth[y]
        above = smooth[y - dy] if has_up else cur
        below = smooth[y + dy] if has_down else cur
        o = out[y]
        for x in range(w):
            up = (cur[x] - above[x]) / fdy if has_up else nan
            down = (below[x] - cur[x]) / fdy if has_down else nan
            if up != up:
                g = down
            elif down != down:
                g = up
            else:
                g = min(up, down)
            o[x] = (g if g == g else np.float32(0.0)) >= thresh


@njit(nogil=True, cache=True)
def extend_down(depth_m, ground, labels, label, x0, y0, x1, y1, rows_px, step_abs_m, step_rel):
    """Continue ``label`` straight down in each column of the window [x0, x1) x [y0, y1) from
    its lowest pixel there, up to rows_px rows, while the next pixel down is inside the window,
    free (labels 0), ground, and its depth (float64) within step_abs_m + step_rel · z_ref of
    the last one taken (z_ref; NaN never is); ``mask.extend_to_feet``'s walk, column by column.

    depth_m: (H, W) float32 metres.  ground: (H, W) bool.  labels: (H, W) uint16, in place.
    Returns the number of pixels labelled."""
    added = 0
    for x in range(x0, x1):
        y = y1 - 1
        while y >= y0 and labels[y, x] != label:
            y -= 1
        if y < y0:
            continue
        z_ref = np.float64(depth_m[y, x])
        for _ in range(rows_px):
            y += 1
            if y >= y1 or labels[y, x] != 0 or not ground[y, x]:
                break
            z = np.float64(depth_m[y, x])
            if not abs(z - z_ref) <= step_abs_m + step_rel * z_ref:
                break
            labels[y, x] = label
            z_ref = z
            added += 1
    return added


@njit(nogil=True, cache=True)
def _typical_count(counts):
    """Pixel-weighted median of the positive entries of (n,) int64 ``counts`` (as float): the
    smallest c of the sorted positive counts whose cumulative sum reaches half their total."""
    c = np.sort(counts[counts > 0])
    half = c.sum() / 2.0
    cum = 0
    for i in range(c.size):
        cum += c[i]
        if cum >= half:
            return np.float64(c[i])
    return np.float64(c[-1])


@njit(nogil=True, cache=True)
def profile_box(labels, label, x0, y0, x1, y1, min_profile_frac, box):
    """Bounding box of ``label`` inside the window [x0, x1) x [y0, y1) over the columns (rows)
    holding more than min_profile_frac · the pixel-weighted median count of the label's columns
    (rows) (``mask.mask_box``).

    labels: (H, W) uint16.  box: (4,) int64 out, (x0, y0, x1, y1) px, x1/y1 exclusive.
    Returns the label's pixel count in the window (0: none, box untouched); with
    min_profile_frac < 1 some column and row always qualify."""
    col_n = np.zeros(x1 - x0, np.int64)
    row_n = np.zeros(y1 - y0, np.int64)
    for y in range(y0, y1):
        for x in range(x0, x1):
            if labels[y, x] == label:
                col_n[x - x0] += 1
                row_n[y - y0] += 1
    total = row_n.sum()
    if total == 0:
        return 0
    lo, hi = _first_last_above(col_n, min_profile_frac * _typical_count(col_n))
    box[0], box[2] = x0 + lo, x0 + hi + 1
    lo, hi = _first_last_above(row_n, min_profile_frac * _typical_count(row_n))
    box[1], box[3] = y0 + lo, y0 + hi + 1
    return total


@njit(nogil=True, cache=True)
def _first_last_above(counts, minimum):
    """(first, last) index of the entries of (n,) ``counts`` above ``minimum``; (-1, -1) if none."""
    lo, hi = -1, -1
    for i in range(counts.size):
        if counts[i] > minimum:
            hi = i
            if lo < 0:
                lo = i
    return lo, hi


@njit(nogil=True, cache=True)
def count_near_label(labels, label, x0, y0, x1, y1, footprint, xs, ys):
    """How many of the pixels (xs[k], ys[k]) lie inside the window [x0, x1) x [y0, y1) with a
    ``label`` pixel of the window at an offset the footprint holds: the mask of the label in the
    window dilated by the footprint (cv2.dilate, anchor at its centre, nothing beyond the
    window), read at those pixels.

    labels: (H, W) uint16.  footprint: (2r + 1, 2r + 1) uint8, nonzero = in.  xs, ys: (K,) int64 px."""
    r_y = footprint.shape[0] // 2
    r_x = footprint.shape[1] // 2
    n = 0
    for k in range(xs.size):
        x, y = xs[k], ys[k]
        if x < x0 or x >= x1 or y < y0 or y >= y1:
            continue
        hit = False
        for oy in range(-r_y, r_y + 1):
            qy = y + oy
            if qy < y0 or qy >= y1:
                continue
            for ox in range(-r_x, r_x + 1):
                qx = x + ox
                if qx < x0 or qx >= x1 or footprint[oy + r_y, ox + r_x] == 0:
                    continue
                if labels[qy, qx] == label:
                    hit = True
                    break
            if hit:
                break
        if hit:
            n += 1
    return n


@njit(nogil=True, cache=True)
def label_depths(depth_m, labels, label, x0, y0, x1, y1, out):
    """The depths of ``label``'s pixels in the window [x0, x1) x [y0, y1), row by row, into
    out[:n] (the window's depth_m[labels == label]); returns n.

    depth_m: (H, W) m.  labels: (H, W) uint16.  out: (≥ window size,) of depth_m's dtype."""
    n = 0
    for y in range(y0, y1):
        for x in range(x0, x1):
            if labels[y, x] == label:
                out[n] = depth_m[y, x]
                n += 1
    return n
