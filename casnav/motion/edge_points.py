"""How tracks on depth edges are judged, beyond the contour judgement of ``judge_tracks``.

A KLT corner whose window straddles an occluding contour may be a T-junction of the contour (no
world point: it slides along the outline) or a surface point beside the edge. The tracker judges
edge tracks across the contour with the near side's depth, and lets some of them keep the
smaller residual of that and of another judgement:

- ``own_depth_alternative``: which tracks may also be judged by their own depth.
- ``left_edge_tracks``: the tracks that were on an edge at their reference frame and are on none
  now. Their reference disparity is the suspect one (the matcher's aggregation window straddled
  the edge there and fattens the near surface), the current one is clean, so the tracker also
  judges them by their current depth alone: the reference position is predicted from the
  current 3-D point (``implied_reference_disparity``), and the reference's disparity is not used.
"""

from __future__ import annotations

import numpy as np

from casnav.motion._mlesac_kernels import backproject


def own_depth_alternative(ref: np.ndarray, on_edge: np.ndarray, either_side: bool,
                          left_edge: bool) -> np.ndarray:
    """(N,) bool: the judged tracks that may also be judged by their own depth, keeping the
    smaller residual of that and the contour judgement. ref: (N,) int64 reference column (-1 =
    not judged); on_edge: (N, W) bool, on a depth edge in each window column (the last = now).
    With ``either_side``: every track on an edge at its reference or now. With ``left_edge``:
    the tracks on an edge at their reference but on none now (a T-junction of an occluding
    contour stays on the contour, so a point that left it is a surface point beside the edge)."""
    n = ref.shape[0]
    if n == 0:
        return np.zeros(0, bool)
    at_ref = (ref >= 0) & on_edge[np.arange(n), np.maximum(ref, 0)]
    now = on_edge[:, -1]
    out = np.zeros(n, bool)
    if either_side:
        out |= (ref >= 0) & (at_ref | now)
    if left_edge:
        out |= at_ref & ~now
    return out


def left_edge_tracks(ref: np.ndarray, on_edge: np.ndarray, disparity_now_px: np.ndarray) -> np.ndarray:
    """(N,) bool: judged tracks on a depth edge at their reference column but on none now, with
    a current disparity. ref: (N,) int64 (-1 = not judged); on_edge: (N, W) bool;
    disparity_now_px: (N,) px, NaN = none."""
    return own_depth_alternative(ref, on_edge, False, True) & np.isfinite(disparity_now_px)


def implied_reference_disparity(xy_now_px: np.ndarray, disparity_now_px: np.ndarray,
                                ref_to_now: np.ndarray, f_px: float, cx: float, cy: float,
                                fB: float) -> np.ndarray:
    """(N,) float64 disparity, px, that a static point seen now at xy_now_px (N, 2) px with
    disparity_now_px (N,) px had in its reference frame, given ref_to_now (N, 4, 4), the motion
    X_now = T X_ref of each track's reference camera. NaN where the point has no depth, the
    motion is unknown, or the point lies behind the reference camera."""
    xy = np.asarray(xy_now_px, np.float64).reshape(-1, 2)
    d = np.asarray(disparity_now_px, np.float64).reshape(-1)
    T = np.asarray(ref_to_now, np.float64).reshape(-1, 4, 4)
    obs = np.ascontiguousarray(np.column_stack((xy, np.where(d > 0, d, np.nan))))
    with np.errstate(divide="ignore", invalid="ignore"):
        X = backproject(obs, f_px, cx, cy, fB)
        # X_ref = R^T (X_now - t)
        Xr = np.einsum("nji,nj->ni", T[:, :3, :3], X - T[:, :3, 3])
        zr = Xr[:, 2]
        return np.where(zr > 0, fB / zr, np.nan)
