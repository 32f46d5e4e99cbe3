"""Range rate of an object from the expansion of its image (looming), independent of stereo depth.

A rigid object at range r is imaged at a scale ∝ 1/r, so the distances between its points grow
as it comes closer: if the distances now are e times those of Δt ago, r_then = e·r_now and

    dr/dt ≈ r_now · (1 − e) / Δt.

Camera rotation moves the image but hardly scales it, so neither the wearer's head turns nor the
stereo depth noise (σ_Z ∝ Z², metres at 10 m) enter; the expansion of a 30 px wide car at 11 m
closing at 3.6 m/s is 20 % over 0.33 s, i.e. 6 px. e is the median of the distance ratios of all
point pairs (robust to a swinging limb or a point that slid), its uncertainty the ratios' robust
spread (at least the tracking noise) over √(points). ``PointHistory`` keeps the positions of the
tracked points by track id over the last frames.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from casnav.objects._expansion_kernels import pair_ratio_stats
from casnav.objects.params import ObjectParams

MAD_TO_SIGMA = 1.4826       # robust sigma of a Gaussian from its median absolute deviation
MEDIAN_EFFICIENCY = 1.2533  # sigma of a sample median / sigma of a sample mean (Gaussian)


class PointHistory:
    """Positions (px) of the tracked points by track id over the last ``frames`` frames."""

    def __init__(self, frames: int):
        self._frames: deque = deque(maxlen=max(int(frames), 1))

    def reset(self) -> None:
        self._frames.clear()

    def push(self, t_s: float, track_ids: np.ndarray, points_px: np.ndarray) -> None:
        """Store one frame: ``track_ids`` (N,) int64, ``points_px`` (N, 2) px, time ``t_s``."""
        ids = np.asarray(track_ids, np.int64).reshape(-1)
        pts = np.asarray(points_px, np.float64).reshape(-1, 2)
        order = np.argsort(ids, kind="stable")
        self._frames.append((float(t_s), ids[order], pts[order]))

    def oldest_with(self, track_ids: np.ndarray, min_points: int):
        """(t_s, present (K,) bool, positions (K, 2) px, frames back) of the oldest stored frame
        holding at least ``min_points`` of ``track_ids`` (K,), or None."""
        ids = np.asarray(track_ids, np.int64)
        n = len(self._frames)
        for k, (t, sid, pts) in enumerate(self._frames):
            if sid.size == 0:
                continue
            pos = np.minimum(np.searchsorted(sid, ids), sid.size - 1)  # searchsorted is >= 0
            present = sid[pos] == ids
            if np.count_nonzero(present) >= min_points:
                return t, present, pts[pos], n - k
        return None


def expansion_ratio(now_px: np.ndarray, then_px: np.ndarray,
                    params: ObjectParams = ObjectParams()) -> tuple[float, float] | None:
    """(e, sigma_e): median ratio of the pairwise distances now / then of the same points, and
    its 1-sigma; None when fewer than 3 points or fewer than 3 pairs are far enough apart.

    now_px, then_px: (K, 2) px, the same K points at the two times (at most
    ``expansion_max_points`` of them are used)."""
    a = np.asarray(now_px, np.float64)
    b = np.asarray(then_px, np.float64)
    if len(a) > params.expansion_max_points:  # an evenly spaced subset bounds the pairs' cost
        keep = np.linspace(0, len(a) - 1, params.expansion_max_points).astype(np.int64)
        a, b = a[keep], b[keep]
    k = len(a)
    if k < 3:
        return None
    stats = np.empty(3)  # the ratios' median, their median absolute deviation, the median distance then
    if pair_ratio_stats(a, b, float(params.expansion_min_pair_px), stats) < 3:
        return None
    e, mad, d_then = (float(v) for v in stats)
    spread = MAD_TO_SIGMA * mad
    # a pair's ratio is at least as noisy as two tracked points at each end of its distance
    floor = 2.0 * params.expansion_track_sigma_px / d_then
    return e, MEDIAN_EFFICIENCY * max(spread, floor) / math.sqrt(k)


def range_rate_from_expansion(range_m: float, e: float, sigma_e: float, dt_s: float) -> tuple[float, float]:
    """(range rate m/s, its 1-sigma): r_now (1 − e) / Δt for an expansion e over ``dt_s``."""
    return range_m * (1.0 - e) / dt_s, range_m * sigma_e / dt_s
