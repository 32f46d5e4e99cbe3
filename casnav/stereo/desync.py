"""Disparity of an unsynchronised pair: the right image was captured ``offset_s`` after the left.

Two free-running UVC cameras paired by timestamp (``casnav.sources.opencv_source``) see the
scene up to ~12 ms apart. While the head turns, the right camera has turned on by then, so every
static point sits elsewhere in the right image than a synchronised camera would have seen it: a
yaw rate ω shifts it by ≈ f·ω·offset (1 + x²/f²) px, which the matcher reads as disparity. At
the sim's yaw rates (up to ~0.5 rad/s) and 8 ms that is ~0.8 px at 320×240 (f = 220 px): a
static wall at 10 m (1.65 px) reads as 6.6 or 20 m.

Over a few milliseconds the camera's translation is negligible (1 cm of walking against a 7.5 cm
baseline changes a disparity by < 0.1 % of the depth), so the right image is the synchronised
one seen through the rotation R_Δ = exp(ω·offset): a static point at p in a synchronised right
image lies at H·p, H = K·R_Δ·K⁻¹, in the late one. The matcher matched left pixel x with the late
right position x − d; the synchronised right position is H⁻¹·(x − d, y), so the disparity is
x − [H⁻¹·(x − d, y)]ₓ. (The vertical part of H⁻¹ is a row misalignment the scanline matcher has
already suffered: it cannot be undone here; see below.)

Where the rates come from (``casnav.pipeline.process``): a tracked point's disparity is corrected
by its own image motion since the last frame (``track_synchronised_disparity``: d + u·offset,
which also holds for a moving object and for the translation's parallax); the dense map, after
the motion stage, by the camera's rotation rate of this frame's ego-motion (``RotationRate``,
assumed constant over the half frame since), so a mover's pixels in the map keep the error of
its own motion. What no correction afterwards can undo is the rows' misalignment the head's
pitch, roll and bob caused over the offset (~0.3-0.5 px at 8 ms on the sim): the scanline
matcher has already matched the wrong rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from casnav.rig import Rig

MIN_INTERVAL_S = 1e-3  # a rotation measured over less time than this gives no rate
MAX_INTERVAL_S = 0.5   # nor one over more: it says little about the rate now (a head turn lasts ~1 s)


@dataclass(frozen=True)
class RotationRate:
    """Angular velocity of the camera: rotvec_radps (3,) float64, rad/s, in the camera frame, such
    that camera coordinates t seconds later are exp(rotvec·t)·X (the motion stage's ego_R
    convention, X_cur = R·X_prev); t_s: when it was measured (the later frame's time)."""

    rotvec_radps: np.ndarray
    t_s: float

    @classmethod
    def from_ego(cls, ego_R: np.ndarray | None, dt_s: float, t_s: float) -> "RotationRate | None":
        """The rate of a rotation ego_R (3, 3) between two frames dt_s apart, or None (no rotation
        known, or frames too close or too far apart in time)."""
        if ego_R is None or not MIN_INTERVAL_S <= dt_s <= MAX_INTERVAL_S:
            return None
        rvec, _ = cv2.Rodrigues(np.asarray(ego_R, np.float64))
        return cls(rvec.ravel() / float(dt_s), float(t_s))

    def rotation_over(self, dt_s: float) -> np.ndarray:
        """R (3, 3) float64 of the camera's rotation over dt_s seconds (X_later = R·X)."""
        R, _ = cv2.Rodrigues(np.asarray(self.rotvec_radps, np.float64) * float(dt_s))
        return R


def synchronised_disparity(disparity_px: np.ndarray, rig: Rig, R_delta: np.ndarray) -> np.ndarray:
    """The disparity a synchronised pair would have given, from ``disparity_px`` of a pair whose
    right image was taken after the camera rotated by R_delta (3, 3), X_right_time = R_delta·X.

    disparity_px: (H, W) float32 px, NaN = invalid. Returns (H, W) float32 px, NaN where the
    input is NaN. Disparities that come out at or below 0 (farther than infinity: noise on far
    points) are kept; depth conversion treats them as invalid.
    """
    d = np.asarray(disparity_px, np.float32)
    h, w = d.shape
    x = np.arange(w, dtype=np.float32)[None, :]
    y = np.arange(h, dtype=np.float32)[:, None]
    return _synchronised(x, y, d, rig, R_delta)


def synchronised_point_disparity(points_px: np.ndarray, disparity_px: np.ndarray, rig: Rig,
                                 R_delta: np.ndarray) -> np.ndarray:
    """``synchronised_disparity`` at points: points_px (N, 2) left-image px, disparity_px (N,)
    px (NaN = unknown). Returns (N,) float32 px."""
    pts = np.asarray(points_px, np.float32).reshape(-1, 2)
    return _synchronised(pts[:, 0], pts[:, 1], np.asarray(disparity_px, np.float32), rig, R_delta)


def track_synchronised_disparity(x_now_px: np.ndarray, x_before_px: np.ndarray, dt_s: float,
                                 disparity_px: np.ndarray, offset_s: float) -> np.ndarray:
    """Disparities of tracked points corrected by each point's own image motion: a point moving
    at u px/s in x was u·offset_s further on when the late right image was taken, so its
    synchronised disparity is d + u·offset_s. This holds for whatever moves it (the head's
    rotation and translation, or the object's own motion, which the rotation cannot know).
    x_now_px, x_before_px: (N,) its x now and dt_s earlier (NaN = no earlier position: NaN out)."""
    u = (np.asarray(x_now_px, np.float32) - np.asarray(x_before_px, np.float32)) / np.float32(dt_s)
    return (np.asarray(disparity_px, np.float32) + u * np.float32(offset_s)).astype(np.float32)


def _synchronised(x, y, d, rig: Rig, R_delta: np.ndarray) -> np.ndarray:
    K = rig.K  # (the rectified pair's: the right camera has the same)
    Hinv = (K @ np.asarray(R_delta, np.float64).T @ np.linalg.inv(K)).astype(np.float32)
    xm = x - d  # matched position in the late right image
    num = Hinv[0, 0] * xm + (Hinv[0, 1] * y + Hinv[0, 2])
    den = Hinv[2, 0] * xm + (Hinv[2, 1] * y + Hinv[2, 2])
    return (x - num / den).astype(np.float32)
