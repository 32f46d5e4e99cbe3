"""One stereo frame through every processing stage: the code live use and replay share.

    left, right ──► depth (numba, releases the GIL) ─┐
         left  ──► KLT tracking (OpenCV)     ────────┴─► motion (ego-motion, evidence) ─► objects

Depth and KLT run concurrently: the disparity kernel runs on a worker thread while this thread
tracks corners. Everything else is sequential and deterministic for a given seed, so a live run
and a replay of the same frames produce the same detections. A pipelined caller (the live loop)
runs ``depth_stage`` of the next frame while ``motion_stage`` finishes this one instead.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np

from casnav.motion.view import VIEW_BLOCKED, ViewMonitor
from casnav.rig import Rig
from casnav.stereo.desync import RotationRate, synchronised_disparity
from casnav.types import DepthMap, FrameResult, StereoFrame


def to_gray(image: np.ndarray) -> np.ndarray:
    """(H, W) uint8 gray from (H, W) uint8 gray or (H, W, 3) uint8 BGR."""
    if image.ndim == 2:
        return image
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


def _default_config():
    from casnav.config import Config

    return Config()


class FrameProcessor:
    """Runs depth ‖ KLT → motion → objects on one frame at a time, and says when the camera
    sees nothing (``casnav.motion.view``: ``FrameResult.status``); meanwhile it reports no
    object (what the object tracker holds then was seen before, or on noise), and the objects
    seen before it are forgotten.

    rig: rectified geometry of the frames.  config: a ``casnav.config.Config`` (defaults if None).
    seed: seeds every random choice (MLESAC samples, box RANSAC) so runs are reproducible.
    Not thread-safe: one processor per stream, called from one thread.
    """

    def __init__(self, rig: Rig, config=None, seed: int = 0):
        from casnav.motion.tracker import MotionTracker
        from casnav.objects.stage import ObjectTracker
        from casnav.stereo.depth import DepthEstimator

        self.rig = rig
        self.config = config if config is not None else _default_config()
        self.depth = DepthEstimator(rig, self.config.depth)
        self.motion = MotionTracker(rig, self.config.motion, seed=seed)
        self.objects = ObjectTracker(rig, self.config.objects, seed=seed)
        self.view = ViewMonitor(self.config.motion)
        self._rotation = None  # RotationRate of the camera from the last ego-motion (casnav.stereo.desync)
        self._last_t_s = None  # time of the last frame processed
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="casnav-depth")
        self.frames_processed = 0

    def process(self, frame: StereoFrame) -> FrameResult:
        """Process one rectified frame; returns detections ranked by urgency. Depth runs in a
        worker thread while this thread tracks the KLT points.

        ``latency_ms`` of the result is this call's wall time; the live loop replaces it with the
        capture-to-result latency.
        """
        self._check_size(frame)
        t0 = time.perf_counter()
        depth_future = self._pool.submit(self._timed_depth, frame)
        klt_ms = self._track(frame)
        depth, depth_ms = depth_future.result()
        return self._finish(frame, depth, depth_ms, klt_ms, t0)

    def depth_stage(self, frame: StereoFrame) -> tuple[DepthMap, float]:
        """The first half of ``process``, for a pipelined caller: (depth map, its ms). It keeps
        no per-stream state, so it may run for the next frame while another thread is in
        ``motion_stage`` for this one."""
        self._check_size(frame)
        return self._timed_depth(frame)

    def motion_stage(self, frame: StereoFrame, depth: DepthMap, depth_ms: float) -> FrameResult:
        """The second half: KLT tracking, motion and objects of ``frame`` given its depth (from
        ``depth_stage``). Frames must come in order, as to ``process``; the result equals it."""
        t0 = time.perf_counter()
        klt_ms = self._track(frame)
        return self._finish(frame, depth, depth_ms, klt_ms, t0)

    def _check_size(self, frame: StereoFrame) -> None:
        if frame.size != tuple(self.rig.image_size):
            from casnav.errors import CasnavError

            raise CasnavError(f"frame {frame.index} is {frame.size[0]}x{frame.size[1]} but the "
                              f"calibration is for {self.rig.width}x{self.rig.height}")

    def _track(self, frame: StereoFrame) -> float:
        t = time.perf_counter()
        refine = self.motion.params.refine_disparity and frame.right is not None
        right = to_gray(frame.right) if refine else None  # only what the tracker uses
        self.motion.track(to_gray(frame.left), frame.t_s, right)
        return (time.perf_counter() - t) * 1e3

    def _finish(self, frame: StereoFrame, depth: DepthMap, depth_ms: float, klt_ms: float,
                t0: float) -> FrameResult:
        t_motion = time.perf_counter()
        unsynced = frame.right_offset_s != 0 and self.config.depth.unsync_correction and \
            self.config.depth.method != "device"
        # an unsynchronised pair's tracks are corrected by their own motion (newborn ones by the last rotation rate)
        offset_s = frame.right_offset_s if unsynced else 0.0
        last = self._rotation.rotation_over(offset_s) if offset_s and self._rotation is not None else None
        motion = self.motion.classify(depth, offset_s, last)
        dt_s = np.inf if self._last_t_s is None else frame.t_s - self._last_t_s
        self._rotation = RotationRate.from_ego(motion.ego_R, dt_s, frame.t_s)
        self._last_t_s = frame.t_s
        if unsynced:  # the dense map (objects, the result) by this frame's rotation rate
            depth = self._synchronised(frame, depth, self._rotation)
        t_objects = time.perf_counter()
        objects = self.objects.update(motion, depth, frame.t_s)
        status = self.view.update(motion, frame.t_s)
        found, nearest, mask = tuple(objects.objects), objects.nearest, objects.mask
        if self.view.blocked:  # what it still holds was seen before, or on noise: the status speaks instead
            found, nearest = (), None
            mask = None if mask is None else np.zeros_like(mask)
            if status == VIEW_BLOCKED:
                self.objects.reset()
        t_end = time.perf_counter()
        self.frames_processed += 1
        stage_ms = {
            "depth": depth_ms,
            "klt": klt_ms,
            "motion": (t_objects - t_motion) * 1e3,
            "objects": (t_end - t_objects) * 1e3,
        }
        return FrameResult(
            index=frame.index,
            t_s=frame.t_s,
            objects=found,
            nearest=nearest,
            latency_ms=(t_end - t0) * 1e3,
            stage_ms=stage_ms,
            mask=mask,
            depth=depth,
            motion=motion,
            view_blocked=self.view.blocked,
            status=status,
        )

    def _synchronised(self, frame: StereoFrame, depth: DepthMap, rate: RotationRate | None) -> DepthMap:
        """The depth map of an unsynchronised pair corrected for the camera's rotation between
        the left and the right capture (``casnav.stereo.desync``) at ``rate`` (None: as it is).

        It runs here, in frame order in live and replay alike, not in the depth stage (which the
        live loop may run frames ahead): the rate comes from the motion stage, this frame's own
        ego-motion (half a frame old). Sim, 8 ms late right camera, static stand seed 101 at
        320x240, bad-1 / MAE of the maps: uncorrected 14.5 % / 0.594 px; by this frame's rate 9.3 /
        0.448; by the last frame's (1.5 frames old) 10.3 / 0.482; by the true rotation 9.0 / 0.441
        (synchronised: 7.8 / 0.423); extrapolating the last two rates: 10.2 / 0.485."""
        if rate is None:
            return depth
        R = rate.rotation_over(frame.right_offset_s)
        return self.depth.depth_map(synchronised_disparity(depth.disparity_px, self.rig, R), depth.confidence)

    def _timed_depth(self, frame: StereoFrame):
        t = time.perf_counter()
        depth = self.depth.compute(frame.left, frame.right, frame.disparity_px, where=f"frame {frame.index}")
        return depth, (time.perf_counter() - t) * 1e3

    def reset(self) -> None:
        """Forget all tracks and objects (e.g. after the camera was lost)."""
        self.motion.reset()
        self.objects.reset()
        self.view.reset()
        self._rotation = self._last_t_s = None

    def close(self) -> None:
        self._pool.shutdown(wait=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
