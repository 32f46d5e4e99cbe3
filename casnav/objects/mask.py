"""Dense whole-object mask: grown from an object's moving points through depth-consistent pixels,
so that a person whose legs alone move is returned as the whole person.

Growth stays inside a window around the moving points (margins ``mask_margin_x_m``,
``mask_margin_y_m`` at the object's depth, at most the largest object ``max_width_m`` x
``max_height_m``), within ± ``mask_depth_range_m`` of its mode depth (an oblique car's side spans its
length in depth), across small depth steps only, and (optionally)
off pixels whose vertical disparity gradient is that of the ground plane seen from head height
(the ground touches every pedestrian's feet at the same depth, so depth alone would leak into it).
"""

from __future__ import annotations

import math

import numpy as np

from casnav.objects._mask_kernels import ROW_AVERAGE_HALF_PX, extend_down, ground_gradient, grow_region, profile_box
from casnav.objects.boxes import depth_range_m
from casnav.objects.params import ObjectParams


def ground_like(disparity_px: np.ndarray, baseline_m: float,
                params: ObjectParams = ObjectParams(), window: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """(H, W) bool: pixels whose disparity grows downwards like the ground plane's.

    On a level ground seen from height h, d = B (y - y_horizon) / h, so dd/dy = B / h px per row,
    while upright objects have dd/dy ≈ 0. A pixel is ground-like when both its upward and its
    downward gradient over ``ground_dy_px`` rows of the (5 px row-averaged) disparity are
    ≥ ``ground_gradient_frac`` · B / h (both, so the bottom rows of an object are not taken).
    disparity_px: (H, W) float32, px, NaN = invalid.
    window: (x0, y0, x1, y1) px; when given, only that part is computed (the result is its shape).
    """
    d = np.asarray(disparity_px, np.float32)
    if window is not None:
        x0, y0, x1, y1 = window
        h, w = d.shape
        dy = max(1, int(params.ground_dy_px))
        m = ROW_AVERAGE_HALF_PX  # half-width of the row average
        ex0, ey0, ex1, ey1 = max(0, x0 - m), max(0, y0 - dy), min(w, x1 + m), min(h, y1 + dy)
        full = ground_like(d[ey0:ey1, ex0:ex1], baseline_m, params)
        return full[y0 - ey0:y1 - ey0, x0 - ex0:x1 - ex0]
    out = np.empty(d.shape, bool)
    ground_gradient(np.ascontiguousarray(d), max(1, int(params.ground_dy_px)),
                    np.float32(params.ground_gradient_frac * baseline_m / params.camera_height_m), out)
    return out


def object_window(seeds_px: np.ndarray, depth_m: float, f_px: float, image_size: tuple[int, int],
                  params: ObjectParams = ObjectParams()) -> tuple[int, int, int, int]:
    """Window (x0, y0, x1, y1) int px where an object's mask may grow: the seeds' bounding box
    enlarged by ``mask_margin_x_m`` / ``mask_margin_y_m`` at ``depth_m``, no larger than the
    largest object (``max_width_m`` x ``max_height_m``) around the seeds' centroid unless the
    seeds themselves span more; clipped to the image.
    seeds_px: (K, 2) float px (x, y).  image_size: (width, height)."""
    s = np.asarray(seeds_px, np.float64).reshape(-1, 2)
    c = s.mean(axis=0)
    px_per_m = f_px / depth_m
    lo, hi = s.min(axis=0), s.max(axis=0) + 1
    w, h = image_size
    bounds = []  # per axis, in float arithmetic (numpy's per-call cost on (2,) arrays is most of it)
    for a, margin_m, max_m in ((0, params.mask_margin_x_m, params.max_width_m),
                               (1, params.mask_margin_y_m, params.max_height_m)):
        lo_a, hi_a, c_a = float(lo[a]), float(hi[a]), float(c[a])
        margin, half_max = margin_m * px_per_m, max_m * px_per_m / 2
        bounds.append((min(max(lo_a - margin, c_a - half_max), lo_a), max(min(hi_a + margin, c_a + half_max), hi_a)))
    (x0, x1), (y0, y1) = bounds
    return (max(0, math.floor(x0)), max(0, math.floor(y0)), min(w, math.ceil(x1)), min(h, math.ceil(y1)))


def grow_object_mask(depth_m: np.ndarray, blocked: np.ndarray, labels: np.ndarray,
                     seeds_px: np.ndarray, object_depth_m: float, label: int,
                     window: tuple[int, int, int, int], params: ObjectParams = ObjectParams(),
                     fb_px_m: float | None = None, step_fb_px_m: float | None = None) -> int:
    """Grow one object's mask into ``labels`` (in place) and return its pixel count.

    depth_m: (H, W) float32 metres, NaN = invalid.  blocked: (H, W) bool (e.g. ground-like).
    labels: (H, W) uint16, 0 = free; pixels already labelled are not taken.
    seeds_px: (K, 2) float px (x, y), the object's moving points.  label: 1..65535.
    The depths taken span ± ``mask_depth_range_m`` around ``object_depth_m``, and at least the
    object's depth range (``depth_range_m``; fb_px_m = f·B, px·m, None = no stereo noise), across
    depth steps up to ``mask_step_abs_m`` + ``mask_step_rel``·Z, or ``mask_step_disparity_px`` in
    disparity when that is more (far away, where one disparity step spans metres; step_fb_px_m =
    f·B, px·m, None = no such floor).
    """
    lo, hi = depth_range_m(object_depth_m, params, fb_px_m)
    lo = min(lo, object_depth_m - params.mask_depth_range_m)
    hi = max(hi, object_depth_m + params.mask_depth_range_m)
    s = np.rint(np.asarray(seeds_px, np.float64).reshape(-1, 2)).astype(np.int64)
    seeds_yx = np.ascontiguousarray(s[:, ::-1])
    x0, y0, x1, y1 = window
    return int(grow_region(np.ascontiguousarray(depth_m, dtype=np.float32),
                           np.ascontiguousarray(blocked, dtype=np.bool_), labels, seeds_yx,
                           np.uint16(label), float(lo), float(hi),
                           float(params.mask_step_abs_m), float(params.mask_step_rel),
                           int(x0), int(y0), int(x1), int(y1),
                           float(params.mask_step_disparity_px / step_fb_px_m) if step_fb_px_m else 0.0))


def extend_to_feet(depth_m: np.ndarray, ground: np.ndarray, labels: np.ndarray, label: int,
                   window: tuple[int, int, int, int], rows_px: int, params: ObjectParams = ObjectParams()) -> int:
    """Continue ``label``'s mask straight down through ground pixels, up to ``rows_px`` rows below
    its lowest pixel in each column of ``window`` (in place); returns the pixels added.

    The bottom ``ground_height_m`` of an object standing on the ground (feet, wheels) lies within
    the ground's height tolerance, so the growth, blocked at ground pixels, stops above it; rows_px
    is that height at the object's depth. A column continues while the next pixel down is free,
    ground and within the mask's depth step (``mask_step_abs_m`` + ``mask_step_rel``·Z) of the one
    above it. depth_m: (H, W) float32 m, NaN = invalid; ground: (H, W) bool; labels: (H, W) uint16."""
    x0, y0, x1, y1 = _clipped(window, labels.shape)
    return int(extend_down(depth_m, ground, labels, labels.dtype.type(label), x0, y0, x1, y1, int(rows_px),
                           float(params.mask_step_abs_m), float(params.mask_step_rel)))


def _clipped(window: tuple[int, int, int, int], shape: tuple[int, int]) -> tuple[int, int, int, int]:
    """``window`` (x0, y0, x1, y1) px, x0, y0 >= 0, clipped to an (H, W) image as slicing clips it."""
    h, w = shape
    x0, y0, x1, y1 = (int(v) for v in window)
    return min(x0, w), min(y0, h), min(x1, w), min(y1, h)


def mask_box(labels: np.ndarray, label: int, window: tuple[int, int, int, int],
             min_profile_frac: float = 0.0) -> tuple[int, int, int, int] | None:
    """Bounding box (x0, y0, x1, y1) int px, x1/y1 exclusive, of ``label`` inside ``window``:
    of the columns (rows) holding more than ``min_profile_frac`` of the pixels of a typical
    column (row) of the label (``_mask_kernels.profile_box``). 0 = every pixel counts; > 0 = a thin leak,
    a few pixels high along the ground at a person's feet or along a smoothed stereo edge, does
    not stretch the box, while a head narrower than the shoulders stays in it."""
    x0, y0, x1, y1 = _clipped(window, labels.shape)
    box = np.empty(4, np.int64)
    if profile_box(labels, labels.dtype.type(label), x0, y0, x1, y1, float(min_profile_frac), box) == 0:
        return None
    return (int(box[0]), int(box[1]), int(box[2]), int(box[3]))
