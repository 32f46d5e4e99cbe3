"""Boxes around independently moving points (Hannuna et al. 2009, section 2.4, and beyond).

The mode depth of the moving points picks the dominant object; a box whose size follows that
depth (a physical size prior over f/Z, taken at the near end of the depth's stereo noise:
``size_depth_m``) is fitted by RANSAC on centroids of 3 random moving points,
maximising the points inside; further objects are found by re-applying the procedure to the points
left outside. Boxes of one object that the small prior split (a car is wider than a person) are
merged when they touch at the same depth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from casnav.objects._box_kernels import SAMPLE_POINTS, best_centroid_box, log_depth_mode, refine_centre
from casnav.objects.params import ObjectParams
from casnav.objects.stats import median

PAIR_POINTS = 2  # the fewest points of an object, all of them strong (ObjectParams.pair_min_residual_sigma)


@dataclass(frozen=True)
class BoxFit:
    """One object hypothesis of one frame.

    box: (x0, y0, x1, y1) float, left-image px, x1/y1 exclusive: the size-prior box(es).
    depth_m: median depth of the inlier points, metres.
    point_idx: (K,) int64 indices of the inlier points into the arrays given to ``find_objects``.
    """

    box: tuple[float, float, float, float]
    depth_m: float
    point_idx: np.ndarray


def mode_depth(depth_m: np.ndarray, params: ObjectParams = ObjectParams()) -> float | None:
    """Mode of a histogram of ln(depth) (bin ``log_depth_bin``), refined to the median of the
    points in the winning bin and its two neighbours.

    depth_m: (N,) float, metres; NaN and depths outside [min_depth_m, max_depth_m] are ignored.
    Returns metres, or None when no valid depth remains.
    """
    z = np.asarray(depth_m, np.float64)
    z = z[np.isfinite(z) & (z >= params.min_depth_m) & (z <= params.max_depth_m)]
    if z.size == 0:
        return None
    # the histogram is smoothed by a 3-tap box filter so that a cluster straddling two bins is
    # not split in half
    return float(np.exp(log_depth_mode(np.log(z), float(np.log(params.min_depth_m)), float(params.log_depth_bin))))


def depth_range_m(depth_m: float, params: ObjectParams = ObjectParams(),
                  fb_px_m: float | None = None, sigma_disparity_px: float | None = None) -> tuple[float, float]:
    """(near, far) metres of the depths that belong to an object at ``depth_m``: its physical
    half-extent ``object_depth_extent_m`` either side, widened by ``depth_sigmas`` disparity
    sigmas (``point_disparity_sigma_px``) of a point's stereo depth, i.e. in disparity space
    d = fB/Z, where the error is Gaussian and does not grow with depth (so the range in metres
    grows as Z², and is asymmetric: far more room behind than in front of a far object).
    fb_px_m: focal length × baseline, px·m; None = no stereo noise (the physical extent only).
    sigma_disparity_px: the points' disparity sigma, px; None = ``point_disparity_sigma_px``.
    """
    near = max(depth_m - params.object_depth_extent_m, 1e-3)
    far = depth_m + params.object_depth_extent_m
    if fb_px_m is None or fb_px_m <= 0:
        return near, far
    sd = params.point_disparity_sigma_px if sigma_disparity_px is None else sigma_disparity_px
    tol_d = params.depth_sigmas * sd
    d_far = fb_px_m / far - tol_d
    return fb_px_m / (fb_px_m / near + tol_d), (fb_px_m / d_far if d_far > 0 else np.inf)


def in_depth_range(z: np.ndarray, depth_m: float, params: ObjectParams = ObjectParams(),
                   fb_px_m: float | None = None, sigma_disparity_px: float | None = None) -> np.ndarray:
    """(N,) bool: depths ``z`` (metres) inside ``depth_range_m(depth_m, ...)``."""
    lo, hi = depth_range_m(depth_m, params, fb_px_m, sigma_disparity_px)
    z = np.asarray(z, np.float64)
    return (z >= lo) & (z <= hi)


def prior_size_px(depth_m: float, f_px: float, params: ObjectParams = ObjectParams()) -> tuple[float, float]:
    """(width, height) px of the size-prior box at ``depth_m``: prior_width_m·f/Z, prior_height_m·f/Z."""
    return params.prior_width_m * f_px / depth_m, params.prior_height_m * f_px / depth_m


def size_depth_m(depth_m: float, params: ObjectParams = ObjectParams(), fb_px_m: float | None = None,
                 sigma_disparity_px: float | None = None) -> float:
    """Depth, metres, at which the size prior of an object whose mode depth is ``depth_m`` is taken:
    ``size_disparity_sigmas`` disparity sigmas nearer (d = fB/Z + k·σ_d). A far object's depth is
    uncertain by σ_d/d (25 % at 1 px of disparity), and a box sized at an overestimated depth is
    smaller than the object: the points on its far corners fall outside. Near objects, whose
    disparity is large, keep their size. fb_px_m None (no stereo) or k = 0: ``depth_m`` itself.
    sigma_disparity_px: the points' disparity sigma, px; None = ``point_disparity_sigma_px``."""
    k = params.size_disparity_sigmas
    if fb_px_m is None or fb_px_m <= 0 or k <= 0:
        return depth_m
    sd = params.point_disparity_sigma_px if sigma_disparity_px is None else sigma_disparity_px
    return fb_px_m / (fb_px_m / depth_m + k * sd)


def inside_box(points_px: np.ndarray, box) -> np.ndarray:
    """(N,) bool: points (N, 2) px inside box (x0, y0, x1, y1), x1/y1 exclusive."""
    x0, y0, x1, y1 = box
    p = np.asarray(points_px)
    return (p[:, 0] >= x0) & (p[:, 0] < x1) & (p[:, 1] >= y0) & (p[:, 1] < y1)


def ransac_box(points_px: np.ndarray, size_px: tuple[float, float], iterations: int,
               rng: np.random.Generator) -> tuple[tuple[float, float, float, float], np.ndarray]:
    """Place a box of fixed size so that it holds the most points.

    Hypotheses are boxes centred on the centroid of 3 random points (``iterations`` of them, plus
    one refinement centred on the median of the best inliers). (Also centring each sample's box
    on the middle of its extent, so that 3 uneven points that fit the box are all held — a far
    car's 3 corners, two at one end — raised object F1 on 320x240 seeds 101+102 0.794 -> 0.819
    and 103+104 0.866 -> 0.872, 105+106 0.846 -> 0.843, 640x400 within +-0.003, with no new
    static-walk event on those seeds; but on the unseen seeds 201+202 at 320x240 it brought
    two false alarms on the static stand and walk and F1 0.849 -> 0.834, and was taken out.
    Session 17, hypotheses also centred on the existing tracks' predicted boxes (at a compatible
    depth), for a far car whose 3 points the centroid box misses by a pixel: F1 0.825 / 0.870 /
    0.857 -> 0.833 / 0.870 / 0.851 at 320x240 101-106 (car_approach s101 0.619 -> 0.766), 0.889 /
    0.926 / 0.908 -> 0.896 / 0.926 / 0.904 at 640x400; not kept.)
    points_px: (N, 2) float, px, N >= 1.  size_px: (width, height) px.
    Returns the box (x0, y0, x1, y1) float px and the (N,) bool inlier mask.
    """
    p = np.asarray(points_px, np.float64)
    n = len(p)
    w, h = size_px
    if n <= SAMPLE_POINTS:
        c = p.mean(axis=0)
    else:
        # 3 distinct indices per hypothesis: those of the 3 smallest of uniform keys per row
        c = np.empty(2)
        best_centroid_box(p, rng.random((iterations, n)), w / 2, h / 2, c)
    inl = np.empty(n, bool)
    refine_centre(p, w / 2, h / 2, c, inl)
    box = (float(c[0] - w / 2), float(c[1] - h / 2), float(c[0] + w / 2), float(c[1] + h / 2))
    return box, inl


def find_objects(points_px: np.ndarray, depth_m: np.ndarray, f_px: float,
                 params: ObjectParams = ObjectParams(),
                 rng: np.random.Generator | None = None, baseline_m: float | None = None,
                 sigma_disparity_px: float | None = None, strong: np.ndarray | None = None) -> list[BoxFit]:
    """All objects among the moving points, in the order found (largest depth mode first); a new
    box touching an earlier one at the same depth is merged into it before the next search.

    points_px: (N, 2) float, px, the moving points only.  depth_m: (N,) float, metres, NaN = unknown.
    f_px: focal length, px.  rng: randomness of RANSAC (seeded by the caller).
    baseline_m: stereo baseline, m: points belong to an object within its depth range including
    the stereo noise (``depth_range_m``, with ``sigma_disparity_px``); None = within its
    physical depth extent only.
    strong: (N,) bool or None: points far off the background model this frame; a group of
    ``params.min_points`` points makes an object, or of two when both are strong.
    """
    fb = None if baseline_m is None else f_px * baseline_m
    sd = sigma_disparity_px
    rng = np.random.default_rng(0) if rng is None else rng
    p = np.asarray(points_px, np.float64).reshape(-1, 2)
    z = np.asarray(depth_m, np.float64).reshape(-1)
    valid = np.isfinite(z) & (z >= params.min_depth_m) & (z <= params.max_depth_m)
    alive = valid.copy()  # points not yet used or discarded
    remaining = np.flatnonzero(alive)
    fits: list[BoxFit] = []
    strong = np.zeros(len(p), bool) if strong is None else np.asarray(strong, bool).reshape(-1)

    def enough(idx):  # points enough for an object
        return idx.size >= params.min_points or (idx.size >= PAIR_POINTS and bool(strong[idx].all()))

    for _ in range(4 * params.max_objects):  # bounded: each pass removes points
        if len(fits) >= params.max_objects or remaining.size < min(params.min_points, PAIR_POINTS):
            break
        zm = mode_depth(z[remaining], params)
        if zm is None:
            break
        near = remaining[in_depth_range(z[remaining], zm, params, fb, sd)]
        if not enough(near):
            alive[near] = False
            remaining = np.flatnonzero(alive)
            continue
        box, inl = ransac_box(p[near], prior_size_px(size_depth_m(zm, params, fb, sd), f_px, params),
                              params.ransac_iterations, rng)
        members = near[inl]
        if not enough(members):
            alive[near] = False  # scattered points at this depth: no object
            remaining = np.flatnonzero(alive)
            continue
        fits = merge_fits(fits + [BoxFit(box, median(z[members]), members)], p, z, f_px, params, fb, sd)
        alive[members] = False
        remaining = np.flatnonzero(alive)
    return fits


def box_gap_px(a, b) -> float:
    """Gap between two boxes, px (0 when they touch or overlap): the larger of the x and y gaps."""
    gx = max(a[0] - b[2], b[0] - a[2], 0.0)
    gy = max(a[1] - b[3], b[1] - a[3], 0.0)
    return float(max(gx, gy))


def fits_largest_object(box, depth_m: float, f_px: float, params: ObjectParams = ObjectParams()) -> bool:
    """Whether a box (x0, y0, x1, y1) px at ``depth_m`` is no larger than the largest object
    (``max_width_m`` x ``max_height_m``): two boxes whose union is larger are not one object (a
    person and false points on the ground at his feet)."""
    s = f_px / max(depth_m, 1e-3)
    return box[2] - box[0] <= params.max_width_m * s and box[3] - box[1] <= params.max_height_m * s


def merge_fits(fits: list[BoxFit], points_px: np.ndarray, depth_m: np.ndarray, f_px: float,
               params: ObjectParams = ObjectParams(), fb_px_m: float | None = None,
               sigma_disparity_px: float | None = None) -> list[BoxFit]:
    """Merge boxes of one object: the farther depth within the nearer one's depth range
    (``depth_range_m``), a metric gap below ``merge_gap_m`` at that depth and a union no larger
    than the largest object (``fits_largest_object``).
    points_px/depth_m: the arrays the fits index into."""
    fits = list(fits)
    merged = True
    while merged and len(fits) > 1:
        merged = False
        for i in range(len(fits)):
            for j in range(i + 1, len(fits)):
                a, b = fits[i], fits[j]
                zmin = min(a.depth_m, b.depth_m)
                lo, hi = depth_range_m(zmin, params, fb_px_m, sigma_disparity_px)
                if not lo <= max(a.depth_m, b.depth_m) <= hi:
                    continue
                if box_gap_px(a.box, b.box) > params.merge_gap_m * f_px / zmin:
                    continue
                idx = np.concatenate([a.point_idx, b.point_idx])
                box = (min(a.box[0], b.box[0]), min(a.box[1], b.box[1]),
                       max(a.box[2], b.box[2]), max(a.box[3], b.box[3]))
                z = median(depth_m[idx])
                if not fits_largest_object(box, z, f_px, params):
                    continue
                fits[i] = BoxFit(box, z, idx)
                del fits[j]
                merged = True
                break
            if merged:
                break
    return fits
