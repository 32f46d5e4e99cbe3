"""The tracks' own sub-pixel disparities: each track's disparity from the dense map, refined
against the right image.

The dense matcher's disparity at a tracked corner is good to ~0.2 px, and its errors change
from frame to frame as the scanline optimum does. The stereo 6-DOF model judges a track by its
disparity's change over the window, so that noise sets how far away an approaching mover is
seen. A corner is the best-textured place there is for a direct search: a 1-D Lucas–Kanade
fit of its left window along the same scanline of the right image, started from the map's
value, with a gain and an offset between the two cameras (whose exposure differs by a few per
cent), finds the shift to ~0.1 px (``_disparity_kernels.refine_disparities``). Where the search
fails, leaves the image or wanders more than ``refine_max_change_px`` from the map's value (a
window on a depth edge, a repeated texture), the map's value and sigma stay.
"""

from __future__ import annotations

import numpy as np

from casnav.motion import _disparity_kernels as DK
from casnav.motion import _klt_kernels as KK
from casnav.motion.params import MotionParams


def refine_track_disparities(left_gray: np.ndarray, right_gray: np.ndarray, pts: np.ndarray,
                             disparity_px: np.ndarray, sigma_px: np.ndarray, disparity_map_px: np.ndarray,
                             params: MotionParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(disparity (N,) float32 px, sigma (N,) float32 px, refined (N,) bool) of the points pts
    (N, 2) px of the rectified left image ``left_gray`` (H, W) uint8, refined against
    ``right_gray`` (H, W) uint8 from disparity_px (N,) px (NaN = none, kept) whose 1-sigma is
    sigma_px (N,) px. A refined point's sigma is ``refine_sigma_scale`` × the window's
    Cramér–Rao bound, at least ``refine_sigma_floor_px``; the others keep theirs. A point whose
    refinement window spans a disparity range above ``refine_max_window_spread_px`` in the dense
    map ``disparity_map_px`` (H, W) px (NaN = invalid) lies on a depth edge, where the window
    mixes two surfaces, and keeps the map's value."""
    p = params
    d = np.asarray(disparity_px, np.float32).copy()
    s = np.asarray(sigma_px, np.float32).copy()
    if len(d) == 0:
        return d, s, np.zeros(0, bool)
    if left_gray.shape != right_gray.shape:
        raise ValueError(f"refine_track_disparities: left image {left_gray.shape} and right image "
                         f"{right_gray.shape} differ in size")
    start = d.astype(np.float64)
    if p.refine_max_window_spread_px > 0:
        hi, lo, _ = KK.window_disparity_range(np.ascontiguousarray(disparity_map_px, np.float32),
                                              np.ascontiguousarray(pts, np.float64), int(p.refine_window_px) // 2)
        with np.errstate(invalid="ignore"):
            start[~(hi - lo <= p.refine_max_window_spread_px)] = np.nan
    dr, bound = DK.refine_disparities(np.ascontiguousarray(left_gray, np.uint8),
                                      np.ascontiguousarray(right_gray, np.uint8),
                                      np.ascontiguousarray(pts, np.float64), start,
                                      int(p.refine_window_px) // 2, int(p.refine_max_iterations),
                                      float(p.refine_epsilon_px), float(p.refine_max_change_px))
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(dr) & (dr >= p.min_disparity_px)
    d[ok] = dr[ok]
    s[ok] = np.fmax(p.refine_sigma_scale * bound[ok], p.refine_sigma_floor_px)
    return d, s, ok
