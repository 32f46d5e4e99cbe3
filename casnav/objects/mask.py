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

import numpy as np

from casnav.objects._mask_kernels import ROW_AVERAGE_HALF_PX, ground_gradient, grow_region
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
    margin = np.array([params.mask_margin_x_m, params.mask_margin_y_m]) * px_per_m
    half_max = np.array([params.max_width_m, params.max_height_m]) * px_per_m / 2
    x0, y0 = np.minimum(np.maximum(lo - margin, c - half_max), lo)
    x1, y1 = np.maximum(np.minimum(hi + margin, c + half_max), hi)
    w, h = image_size
    return (int(max(0, np.floor(x0))), int(max(0, np.floor(y0))),
            int(min(w, np.ceil(x1))), int(min(h, np.ceil(y1))))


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
    x0, y0, x1, y1 = window
    sub = labels[y0:y1, x0:x1]
    own = sub == label
    has = own.any(axis=0)
    if not has.any() or rows_px <= 0:
        return 0
    n_rows = y1 - y0
    cols = np.flatnonzero(has)
    y = (n_rows - 1 - np.argmax(own[::-1], axis=0))[cols]  # each column's lowest mask row
    z_ref = depth_m[y0 + y, x0 + cols].astype(np.float64)
    alive = np.ones(len(cols), bool)
    added = 0
    for _ in range(int(rows_px)):
        y = y + 1
        alive &= y < n_rows
        if not alive.any():
            break
        yy = np.minimum(y, n_rows - 1)
        z = depth_m[y0 + yy, x0 + cols].astype(np.float64)
        with np.errstate(invalid="ignore"):
            step_ok = np.abs(z - z_ref) <= params.mask_step_abs_m + params.mask_step_rel * z_ref
        alive &= (sub[yy, cols] == 0) & ground[y0 + yy, x0 + cols] & step_ok
        sub[yy[alive], cols[alive]] = label
        z_ref = np.where(alive, z, z_ref)
        added += int(alive.sum())
    return added


def _typical_count(counts: np.ndarray) -> float:
    """Pixel-weighted median of per-column (per-row) pixel counts: the count of the column (row)
    in which a typical pixel of the mask lies."""
    c = np.sort(counts[counts > 0]).astype(np.float64)
    cum = np.cumsum(c)
    return float(c[np.searchsorted(cum, cum[-1] / 2)])


def mask_box(labels: np.ndarray, label: int, window: tuple[int, int, int, int],
             min_profile_frac: float = 0.0) -> tuple[int, int, int, int] | None:
    """Bounding box (x0, y0, x1, y1) int px, x1/y1 exclusive, of ``label`` inside ``window``:
    of the columns (rows) holding more than ``min_profile_frac`` of the pixels of a typical
    column (row) of the label (``_typical_count``). 0 = every pixel counts; > 0 = a thin leak,
    a few pixels high along the ground at a person's feet or along a smoothed stereo edge, does
    not stretch the box, while a head narrower than the shoulders stays in it."""
    x0, y0, x1, y1 = window
    sub = labels[y0:y1, x0:x1] == label
    col_n = sub.sum(axis=0)
    if col_n.max(initial=0) == 0:
        return None
    row_n = sub.sum(axis=1)
    cols = np.flatnonzero(col_n > min_profile_frac * _typical_count(col_n))
    rows = np.flatnonzero(row_n > min_profile_frac * _typical_count(row_n))
    return (x0 + int(cols[0]), y0 + int(rows[0]), x0 + int(cols[-1]) + 1, y0 + int(rows[-1]) + 1)
