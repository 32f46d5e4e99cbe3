"""Offline replay of a clip through the live pipeline's stages.

``replay_clip`` writes into ``out_dir``:
  detections.jsonl   one line per processed frame (clip spec v1), flushed as it goes
  masks/NNNNNN.png   uint16 object ids per pixel (clip spec v1)
  annotated.mp4      boxes, ids, depth, TTC, tracked points, GT boxes, disparity inset
  sound.wav          what the wearer would have heard (2-channel int16, left = left ear)
  summary.json       frames, fps, per-stage milliseconds, drops, when the camera saw nothing

Every frame goes through the same ``FrameProcessor`` as ``casnav run``; only the timing differs
(replay processes the frames as fast as it can, so nothing is dropped). As live, a clip faster
than the analysis rate (``MotionParams.analysis_fps``) is thinned to it (``casnav.pipeline.rate``):
the skipped frames get no detection line and no mask, and the video shows them with the last
result, which is what the wearer hears until the next one.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from casnav.errors import CasnavError
from casnav.pipeline.rate import FrameGate

ProgressFn = Callable[[int, int], None]  # (frames done, frames total)


@dataclass
class StageStats:
    """Per-stage wall-time samples in milliseconds."""

    samples: dict = field(default_factory=dict)

    def add(self, stage_ms: dict) -> None:
        for k, v in stage_ms.items():
            self.samples.setdefault(k, []).append(float(v))

    def summary(self) -> dict:
        return {k: {"median": round(float(np.median(v)), 3), "p95": round(float(np.percentile(v, 95)), 3),
                    "max": round(float(np.max(v)), 3)}
                for k, v in self.samples.items() if v}


def replay_clip(clip_path, out_dir, config=None, progress: ProgressFn | None = None, *,
                video: bool = True, sound: bool = True, masks: bool = True,
                max_frames: int | None = None, seed: int = 0) -> Path:
    """Run the whole pipeline on a clip (any layout ``open_clip`` reads) and write the outputs.

    Returns ``out_dir``. On an exception the files written so far stay readable
    (detections.jsonl is flushed line by line; the video and WAV are closed).
    """
    from casnav.io.clip import open_clip
    from casnav.pipeline.process import FrameProcessor

    out_dir = Path(out_dir)
    clip = open_clip(clip_path)
    if config is None:
        from casnav.config import Config

        config = Config()
    n_total = len(clip) if max_frames is None else min(len(clip), int(max_frames))
    if n_total == 0:
        raise CasnavError(f"{clip_path}: the clip has no frames")
    out_dir.mkdir(parents=True, exist_ok=True)
    if masks:
        (out_dir / "masks").mkdir(exist_ok=True)

    processor = FrameProcessor(clip.rig, config, seed=seed)
    gate = FrameGate(config.motion.analysis_fps)
    stats = StageStats()
    video_out = None
    sonifier = None
    if video:
        from casnav.viz.annotate import annotate
        from casnav.viz.video import VideoOut

        video_out = VideoOut(out_dir / "annotated.mp4", clip.fps)
    if sound:
        from casnav.sound.offline import OfflineSonifier

        sonifier = OfflineSonifier(config.sound, clip.rig)
    t_first = None
    t_last = None
    n_done = 0  # frames read (analysed or skipped)
    n_analysed = 0
    n_with_objects = 0
    view_events: list[list] = []  # [t_s, "view_blocked" | "view_clear"] (casnav.motion.view)
    blocked_s = 0.0  # time the view was blocked, s
    blocked_since = None
    right_offsets_ms: list[float] = []  # |right - left capture time| of the analysed frames
    result = None
    wall0 = time.perf_counter()
    det_path = out_dir / "detections.jsonl"
    try:
        with open(det_path, "w", encoding="utf-8") as det:
            for frame in clip:
                if n_done >= n_total:
                    break
                if t_first is None:
                    t_first = frame.t_s
                t_last = frame.t_s
                if gate.take(frame.t_s):
                    result = processor.process(frame)
                    stats.add(dict(result.stage_ms, total=result.latency_ms))
                    right_offsets_ms.append(abs(frame.right_offset_s) * 1e3)
                    det.write(json.dumps(result.to_json()) + "\n")
                    det.flush()
                    if masks and result.mask is not None:
                        cv2.imwrite(str(out_dir / "masks" / f"{frame.index:06d}.png"),
                                    result.mask.astype(np.uint16))
                    if sonifier is not None:
                        # The cue starts when the frame would have been processed live.
                        sonifier.push(frame.t_s - t_first + result.latency_ms / 1e3, result.objects)
                    if result.status is not None:
                        view_events.append([round(frame.t_s - t_first, 3), result.status])
                        if sonifier is not None:
                            sonifier.status(frame.t_s - t_first + result.latency_ms / 1e3, result.status)
                    if result.view_blocked and blocked_since is None:
                        blocked_since = frame.t_s
                    elif not result.view_blocked and blocked_since is not None:
                        blocked_s += frame.t_s - blocked_since
                        blocked_since = None
                    n_with_objects += bool(result.objects)
                    n_analysed += 1
                if video_out is not None:  # (a skipped frame shows the last result: the gate takes the first)
                    video_out.write(annotate(frame, result, gt=frame.gt))
                n_done += 1
                if progress is not None:
                    progress(n_done, n_total)
    finally:
        processor.close()
        if video_out is not None:
            video_out.close()
        wall_s = time.perf_counter() - wall0
        duration_s = 0.0
        if t_first is not None:
            duration_s = (t_last - t_first) + 1.0 / clip.fps
        if blocked_since is not None:  # blocked to the end
            blocked_s += t_last - blocked_since + 1.0 / clip.fps
        if sonifier is not None and n_analysed:
            sonifier.write_wav(out_dir / "sound.wav", duration_s)
        summary = {
            "clip": str(clip_path),
            "frames": n_analysed,
            "frames_in_clip": len(clip),
            "frames_read": n_done,
            "skipped": gate.skipped,  # thinned to the analysis rate (MotionParams.analysis_fps)
            "analysis_fps": round(n_analysed / duration_s, 2) if duration_s > 0 else None,
            "dropped": 0,
            "duration_s": round(duration_s, 3),
            "wall_s": round(wall_s, 3),
            "fps_processed": round(n_analysed / wall_s, 2) if wall_s > 0 else None,
            "frames_with_objects": n_with_objects,
            "view_events": view_events,  # the camera saw nothing / again (casnav.motion.view)
            "view_blocked_s": round(blocked_s, 3),
            # an unsynchronised pair (two free-running cameras; casnav.stereo.desync), else null
            "right_offset_ms": None if not any(right_offsets_ms) else {
                "median": round(float(np.median(right_offsets_ms)), 3), "max": round(max(right_offsets_ms), 3)},
            "stage_ms": stats.summary(),
            "size": list(clip.rig.image_size),
        }
        (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return out_dir
