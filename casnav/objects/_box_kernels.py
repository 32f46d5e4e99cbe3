"""numba kernel of the boxes' RANSAC (``boxes.ransac_box``): 3-point centroid hypotheses of a
fixed-size box, scored by the points they hold. Pure: imports only numpy, numba and the shared
median (``casnav._stat_kernels``)."""

import numpy as np
from numba import njit

from casnav._stat_kernels import median

SAMPLE_POINTS = 3  # points per hypothesis, whose centroid centres its box


@njit(nogil=True, cache=True)
def best_centroid_box(points_px, keys, half_w_px, half_h_px, centre):
    """Score one hypothesis per row of ``keys``: the box of half-size (half_w_px, half_h_px)
    centred on the centroid of the ``SAMPLE_POINTS`` points of smallest key in that row, taken
    in increasing key order (those argsort(keys[r])[:3] picks; equal keys: the lower index
    first), summed in that order and divided by 3, as numpy's mean of them is. Its score is
    the number of points p with |p_x − c_x| < half_w_px and |p_y − c_y| < half_h_px.

    points_px: (N, 2) float64 px, N > SAMPLE_POINTS.  keys: (I, N) float64, I >= 1 (uniform
    random keys).  centre: (2,) float64 out, px, the best hypothesis' centre (the first of
    equal scores). Returns its score."""
    n = points_px.shape[0]
    inf = np.inf
    best = -1
    for r in range(keys.shape[0]):
        row = keys[r]
        # the three smallest keys, in increasing order (strict <: equal keys keep index order)
        k0, k1, k2 = inf, inf, inf
        i0, i1, i2 = -1, -1, -1
        for i in range(n):
            v = row[i]
            if v < k2:
                if v < k1:
                    k2, i2 = k1, i1
                    if v < k0:
                        k1, i1 = k0, i0
                        k0, i0 = v, i
                    else:
                        k1, i1 = v, i
                else:
                    k2, i2 = v, i
        cx = (points_px[i0, 0] + points_px[i1, 0] + points_px[i2, 0]) / SAMPLE_POINTS
        cy = (points_px[i0, 1] + points_px[i1, 1] + points_px[i2, 1]) / SAMPLE_POINTS
        count = 0
        for i in range(n):
            if abs(points_px[i, 0] - cx) < half_w_px and abs(points_px[i, 1] - cy) < half_h_px:
                count += 1
        if count > best:
            best = count
            centre[0] = cx
            centre[1] = cy
    return best


@njit(nogil=True, cache=True)
def log_depth_mode(log_depth, lo, bin_width):
    """Median of the values of ``log_depth`` in the mode bin of their histogram (bins of
    ``bin_width`` from ``lo``, smoothed by a 3-tap box filter; the first of equal counts) and
    its two neighbours (``boxes.mode_depth``): the middle value, or the mean of the two middle
    ones for an even count.

    log_depth: (N,) float64 ln(metres), N >= 1, every value >= lo.  Returns ln(metres)."""
    n = log_depth.size
    bins = np.empty(n, np.int64)
    for i in range(n):
        bins[i] = np.int64(np.floor((log_depth[i] - lo) / bin_width))
    n_bins = bins.max() + 1
    counts = np.zeros(n_bins, np.int64)
    for i in range(n):
        counts[bins[i]] += 1
    best, best_count = 0, -1
    for b in range(n_bins):
        c = counts[b]
        if b > 0:
            c += counts[b - 1]
        if b + 1 < n_bins:
            c += counts[b + 1]
        if c > best_count:
            best, best_count = b, c
    near = np.empty(n)
    m = 0
    for i in range(n):
        if abs(bins[i] - best) <= 1:
            near[m] = log_depth[i]
            m += 1
    return median(near[:m])


@njit(nogil=True, cache=True)
def refine_centre(points_px, half_w_px, half_h_px, centre, inliers):
    """The inliers of the box of half-size (half_w_px, half_h_px) centred on ``centre``
    (|p_x − c_x| < half_w_px and |p_y − c_y| < half_h_px), and its refinement: the box centred
    on the inliers' median (x, y) replaces it when it holds at least as many points.

    points_px: (N, 2) float64 px.  centre: (2,) float64 px, in/out.  inliers: (N,) bool out,
    the final box's. Returns their number."""
    n = points_px.shape[0]
    count = 0
    for i in range(n):
        inliers[i] = abs(points_px[i, 0] - centre[0]) < half_w_px and abs(points_px[i, 1] - centre[1]) < half_h_px
        count += inliers[i]
    if count == 0:
        return 0
    xs = np.empty(count)
    ys = np.empty(count)
    m = 0
    for i in range(n):
        if inliers[i]:
            xs[m] = points_px[i, 0]
            ys[m] = points_px[i, 1]
            m += 1
    rx, ry = median(xs), median(ys)
    count_r = 0
    for i in range(n):
        if abs(points_px[i, 0] - rx) < half_w_px and abs(points_px[i, 1] - ry) < half_h_px:
            count_r += 1
    if count_r < count:
        return count
    centre[0], centre[1] = rx, ry
    for i in range(n):
        inliers[i] = abs(points_px[i, 0] - rx) < half_w_px and abs(points_px[i, 1] - ry) < half_h_px
    return count_r
