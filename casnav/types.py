"""Values exchanged between pipeline stages.

Every array states its shape, dtype and units. Stages exchange these frozen dataclasses; a stage
never mutates what it receives (copy across threads). Conventions follow OpenCV/KITTI: image x to
the right, y down; camera frame x right, y down, z forward (metres); boxes are
``(x0, y0, x1, y1)`` in left-image pixels with x1/y1 exclusive.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class GTObject:
    """Ground truth of one object in one frame (``gt/objects.jsonl`` entry of the clip spec).

    box: (x0, y0, x1, y1) int, left-image px, x1/y1 exclusive.
    depth_m: median depth of its visible pixels, metres.
    position_m: (3,) centre in the left camera frame at this frame, metres.
    velocity_mps: (3,) velocity relative to the ground, in the camera frame, m/s.
    """

    id: int
    box: tuple[int, int, int, int]
    depth_m: float
    position_m: tuple[float, float, float]
    velocity_mps: tuple[float, float, float]
    moving: bool
    visible_px: int
    extra: dict = field(default_factory=dict)  # unknown/extra keys kept verbatim (e.g. "class")


@dataclass(frozen=True)
class FrameGT:
    """Optional ground truth for one stereo frame.

    disparity_px: (H, W) float32, left-image px, NaN = unknown. None if the clip has none.
    moving_ids: (H, W) uint16, id of the independently moving object at each pixel, 0 = static.
    objects: per-object ground truth, or None if the clip has no objects.jsonl.
    """

    disparity_px: np.ndarray | None = None
    moving_ids: np.ndarray | None = None
    objects: tuple[GTObject, ...] | None = None


@dataclass(frozen=True)
class StereoFrame:
    """One rectified stereo pair.

    index: frame index in its source (0-based, monotonic).
    t_s: capture time in seconds (clip timestamps.csv, or a monotonic device clock).
    left, right: (H, W) uint8 grayscale or (H, W, 3) uint8 BGR; same shape, rectified.
    gt: ground truth when the source has it.
    disparity_px: the camera's own disparity of the left image when it computes one (OAK-D
        on-device stereo), (H, W) float32 px, NaN = invalid; used by depth method "device".
    right_offset_s: capture time of the right image minus that of the left, s: 0 for a
        synchronised pair (OAK-D, side-by-side camera), up to the pairing limit for two
        free-running cameras (``casnav.stereo.desync``).
    """

    index: int
    t_s: float
    left: np.ndarray
    right: np.ndarray
    gt: FrameGT | None = None
    disparity_px: np.ndarray | None = None
    right_offset_s: float = 0.0

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in px."""
        return int(self.left.shape[1]), int(self.left.shape[0])


@dataclass(frozen=True)
class DepthMap:
    """Dense depth of the left image.

    disparity_px: (H, W) float32, px, NaN = invalid.
    depth_m: (H, W) float32, metres, NaN = invalid (f·B/d).
    sigma_depth_m: (H, W) float32, metres, 1-sigma depth uncertainty Z²·σ_d/(f·B), NaN = invalid.
    confidence: (H, W) float32 in [0, 1], 0 = no support.
    """

    disparity_px: np.ndarray
    depth_m: np.ndarray
    sigma_depth_m: np.ndarray
    confidence: np.ndarray


@dataclass(frozen=True)
class MotionEstimate:
    """Sparse independent-motion evidence for one frame (output of the motion stage).

    points_px: (N, 2) float32, current left-image positions of the tracked points, px.
    track_ids: (N,) int64, stable id of each point's trajectory.
    depth_m: (N,) float32, depth of each point at this frame, metres, NaN = unknown.
    residual: (N,) float32, residual w.r.t. the background model, normalised (≈ sigmas), NaN = unknown.
    moving_prob: (N,) float32 in [0, 1], temporally integrated probability of independent motion.
    moving: (N,) bool, decision: the point belongs to an independently moving object.
    ego_R: (3, 3) float64 or None, rotation taking points of the previous camera frame to the
        current one (X_cur = R X_prev + t).
    ego_t_m: (3,) float64 or None, translation of that transform, metres.
    model: name of the background model used ("homography" or "stereo6dof").
    """

    points_px: np.ndarray
    track_ids: np.ndarray
    depth_m: np.ndarray
    residual: np.ndarray
    moving_prob: np.ndarray
    moving: np.ndarray
    ego_R: np.ndarray | None = None
    ego_t_m: np.ndarray | None = None
    model: str = ""


@dataclass(frozen=True)
class TrackedObject:
    """One independently moving object, as reported in ``detections.jsonl``.

    box: (x0, y0, x1, y1) int, left-image px, x1/y1 exclusive.
    depth_m: mode depth of its moving points, metres.
    position_m: (3,) centre in the left camera frame, metres.
    velocity_mps: (3,) velocity relative to the ground in the camera frame, m/s, or None (too new).
    approaching: True if its distance to the wearer is decreasing.
    ttc_s: time to contact in seconds, or None when not approaching.
    score: confidence in [0, 1].
    """

    id: int
    box: tuple[int, int, int, int]
    depth_m: float
    position_m: tuple[float, float, float]
    velocity_mps: tuple[float, float, float] | None
    approaching: bool
    ttc_s: float | None
    score: float

    def to_json(self) -> dict:
        """The object as a ``detections.jsonl`` entry (clip spec v1)."""
        return {
            "id": int(self.id),
            "box": [int(v) for v in self.box],
            "depth_m": round(float(self.depth_m), 3),
            "position_m": [round(float(v), 3) for v in self.position_m],
            "velocity_mps": None if self.velocity_mps is None else [round(float(v), 3) for v in self.velocity_mps],
            "approaching": bool(self.approaching),
            "ttc_s": None if self.ttc_s is None else round(float(self.ttc_s), 3),
            "score": round(float(self.score), 3),
        }


@dataclass(frozen=True)
class FrameResult:
    """Everything the pipeline produced for one frame.

    objects: ranked by urgency (most urgent first).
    nearest: id of the object that is sonified, or None.
    mask: (H, W) uint16 object ids (0 = background), or None.
    latency_ms: capture timestamp -> result, wall clock (live) or processing time (replay).
    stage_ms: per-stage wall time, e.g. {"depth": 4.1, "motion": 2.0, "objects": 0.3}.
    view_blocked: True while the camera sees nothing (``casnav.motion.view``).
    status: a status event raised at this frame ("view_blocked", "view_clear") or None.
    """

    index: int
    t_s: float
    objects: tuple[TrackedObject, ...]
    nearest: int | None
    latency_ms: float
    stage_ms: dict
    mask: np.ndarray | None = None
    depth: DepthMap | None = None
    motion: MotionEstimate | None = None
    view_blocked: bool = False
    status: str | None = None

    def to_json(self) -> dict:
        """The ``detections.jsonl`` line of this frame (clip spec v1)."""
        return {
            "frame": int(self.index),
            "t_s": round(float(self.t_s), 6),
            "latency_ms": round(float(self.latency_ms), 2),
            "objects": [o.to_json() for o in self.objects],
            "nearest": None if self.nearest is None else int(self.nearest),
        }
