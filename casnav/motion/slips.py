"""Track slips: a KLT step that the background hypothesis explains better than LK's own match.

On periodic texture (a facade's windows, railings, tiles) a big image step — a fast head turn —
can take Lucas–Kanade to the neighbouring repeat of a static point's pattern, and the
forward–backward check passes because the backward step locks onto the same wrong repeat. The
track then sits a period away from where the camera's motion puts it, for as long as the slipped
step stays inside the judged window: a few points on one facade, moving together, look like an
object (measured: three new corners on a facade 25 m away at 640x400, 26–28 px off in one
frame, a static-walk false alarm of 6 frames).

The test, for every track whose last step disagrees with the fitted camera motion by more than
``slip_sigmas`` of its localisation noise: LK is run again from the previous frame's position
with the position the camera motion predicts for a static point as its start (one pyramid
level). When that converges at least ``slip_min_sep_px`` away from LK's own match and its patch
matches the previous frame's patch clearly better (mean absolute difference at most
``slip_match_ratio`` of LK's match), the static explanation is the better match: the step was a
slip. The caller then forgets the track's past (it is a new point from now on, keeping its id
and evidence), so the slip is never judged. A mover's track does not pass the test: where a
static point would be, the image shows the background, not its patch.
"""

from __future__ import annotations

import cv2
import numpy as np

from casnav.motion._mlesac_kernels import backproject
from casnav.motion.egomotion import StereoGeometry
from casnav.motion.params import MotionParams


def static_predictions(xy0_px: np.ndarray, disparity0_px: np.ndarray, step: np.ndarray,
                       geom: StereoGeometry) -> np.ndarray:
    """(N, 2) float64 current image positions, px, of static points seen at xy0_px (N, 2) with
    disparity disparity0_px (N,) px in the previous frame, under the camera motion ``step``
    (4, 4; X_cur = step X_prev); NaN where the point has no depth or lands behind the camera."""
    xy0 = np.asarray(xy0_px, np.float64).reshape(-1, 2)
    d0 = np.asarray(disparity0_px, np.float64).reshape(-1)
    out = np.full(xy0.shape, np.nan)
    ok = np.isfinite(xy0[:, 0]) & np.isfinite(d0) & (d0 > 0)
    if not ok.any():
        return out
    X = backproject(np.ascontiguousarray(np.column_stack((xy0[ok], d0[ok]))), geom.f_px, geom.cx, geom.cy, geom.fB)
    Xc = X @ step[:3, :3].T + step[:3, 3]
    front = Xc[:, 2] > 0
    rows = np.flatnonzero(ok)[front]
    out[rows, 0] = geom.f_px * Xc[front, 0] / Xc[front, 2] + geom.cx
    out[rows, 1] = geom.f_px * Xc[front, 1] / Xc[front, 2] + geom.cy
    return out


def _patch(img: np.ndarray, centre_px: np.ndarray, side_px: int) -> np.ndarray:
    """(side_px, side_px) float32 patch of img centred at centre_px (bilinear, sub-pixel)."""
    return cv2.getRectSubPix(img, (side_px, side_px), (float(centre_px[0]), float(centre_px[1]))).astype(np.float32)


def find_slips(prev_gray: np.ndarray, gray: np.ndarray, xy0_px: np.ndarray, xy1_px: np.ndarray,
               disparity0_px: np.ndarray, var_px2: np.ndarray, step: np.ndarray, geom: StereoGeometry,
               params: MotionParams) -> np.ndarray:
    """(N,) bool: the tracks whose last step was a slip (see the module docstring).

    prev_gray, gray: (H, W) uint8 previous and current left images; xy0_px, xy1_px: (N, 2) the
    tracks' positions in them, px; disparity0_px: (N,) previous disparity, px (NaN = none: not
    tested); var_px2: (N,) variance of the step's position difference per axis, px²; step: (4, 4)
    camera motion previous → current (X_cur = step X_prev). Off (all False) when
    ``params.slip_sigmas`` is 0."""
    n = np.asarray(xy1_px).reshape(-1, 2).shape[0]
    slipped = np.zeros(n, bool)
    p = params
    if p.slip_sigmas <= 0 or n == 0 or not np.isfinite(step[0, 0]):
        return slipped
    xy0 = np.asarray(xy0_px, np.float64).reshape(-1, 2)
    xy1 = np.asarray(xy1_px, np.float64).reshape(-1, 2)
    pred = static_predictions(xy0, disparity0_px, step, geom)
    with np.errstate(invalid="ignore"):
        far = ((xy1 - pred) ** 2).sum(axis=1) > p.slip_sigmas ** 2 * np.asarray(var_px2, np.float64)
    cand = np.flatnonzero(far)
    if cand.size == 0:
        return slipped
    side = p.lk_window_px
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, p.lk_max_iterations, p.lk_epsilon_px)
    start = np.ascontiguousarray(pred[cand].reshape(-1, 1, 2), np.float32)
    alt, st, _ = cv2.calcOpticalFlowPyrLK(prev_gray, gray, np.ascontiguousarray(xy0[cand].reshape(-1, 1, 2), np.float32),
                                          start, winSize=(side, side), maxLevel=1, criteria=crit,
                                          flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
    alt = alt.reshape(-1, 2).astype(np.float64)
    for j, k in enumerate(cand):
        if not st[j, 0] or np.hypot(*(alt[j] - xy1[k])) < p.slip_min_sep_px:
            continue
        template = _patch(prev_gray, xy0[k], side)
        own = np.abs(_patch(gray, xy1[k], side) - template).mean()  # mean absolute grey-level difference
        static = np.abs(_patch(gray, alt[j], side) - template).mean()
        slipped[k] = static <= p.slip_match_ratio * own
    return slipped
