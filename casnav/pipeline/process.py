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
        self.motion.track(to_gray(frame.left), frame.t_s)
        return (time.perf_counter() - t) * 1e3

    def _finish(self, frame: StereoFrame, depth: DepthMap, depth_ms: float, klt_ms: float,
                t0: float) -> FrameResult:
        t_motion = time.perf_counter()
        motion = self.motion.classify(depth)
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

    def _timed_depth(self, frame: StereoFrame):
        t = time.perf_counter()
        depth = self.depth.compute(frame.left, frame.right, frame.disparity_px, where=f"frame {frame.index}")
        return depth, (time.perf_counter() - t) * 1e3

    def reset(self) -> None:
        """Forget all tracks and objects (e.g. after the camera was lost)."""
        self.motion.reset()
        self.objects.reset()
        self.view.reset()

    def close(self) -> None:
        self._pool.shutdown(wait=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
