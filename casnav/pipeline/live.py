"""The live pipeline: capture thread → processing → output threads, with latency always metered.

    source ─► [capture] ─LatestQueue(1)─► [depth] ─LatestQueue(1)─► [process] ─┬─► [sound] ─► [haptics]
                 │                                                              ├─► [detections]
                 └─► Recorder (own thread)                                      └─► [preview]

[depth] runs ``processor.depth_stage`` and [process] ``processor.motion_stage`` (KLT, motion,
objects), so the depth of frame n + 1 is computed while frame n finishes (``LiveParams.pipelined``;
without it, or for a processor without the two stages, [process] runs ``processor.process``).

Every queue is a bounded :class:`LatestQueue` that keeps the newest item and counts drops, so when
processing is slower than the camera, frames are dropped (and counted) instead of piling up, and
latency stays bounded. Latency is measured per frame from the capture instant (the camera's
monotonic timestamp, or the arrival time for clips and simulations) to the detection and to the
sound parameter update. Status events (camera lost/back, overload/recovered, and from the
processor view blocked/clear) go to the audio output as status sounds and to the log. Nothing here prints; messages go to ``logging``.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

from casnav.errors import CasnavError, DeviceError
from casnav.pipeline.latency import LatencyMeter
from casnav.pipeline.params import LiveParams
from casnav.pipeline.queues import LatestQueue, QueueClosed
from casnav.pipeline.rate import FrameGate
from casnav.sources.base import CorruptFrame, SourceLost, check_frame
from casnav.types import FrameResult, StereoFrame

log = logging.getLogger("casnav.live")

CAMERA_LOST = "camera_lost"
CAMERA_BACK = "camera_back"
OVERLOAD = "overload"
RECOVERED = "recovered"


@dataclass
class LiveStats:
    """Summary of a live run (``to_json()`` is what ``casnav bench live --json`` prints).

    frames_in: frames delivered by the source (corrupt ones included).
    frames_out: frames fully processed.  skipped: frames left out by design, a source faster than
    the analysis rate being thinned to it (``casnav.pipeline.rate``).  dropped: frames discarded
    unprocessed because a newer one arrived.  corrupt: frames rejected by the frame check.
    seconds: wall time of the run.  latency_ms: capture → sound update (capture → detection when
    there is no sound path), {count, p50, p95, max}.  detect_latency_ms: capture → detection.
    events: (t_s since start, name) status events.  output_dropped: per output thread, results it
    skipped.  right_offset_ms: |right - left capture time| of the processed pairs, {count, p50,
    p95, max}, or None for a synchronised camera (``casnav.stereo.desync``).
    """

    frames_in: int = 0
    frames_out: int = 0
    skipped: int = 0
    dropped: int = 0
    corrupt: int = 0
    processing_errors: int = 0
    reconnects: int = 0
    seconds: float = 0.0
    latency_ms: dict = field(default_factory=dict)
    detect_latency_ms: dict = field(default_factory=dict)
    events: list = field(default_factory=list)
    output_dropped: dict = field(default_factory=dict)
    recorder: dict | None = None
    audio: dict | None = None
    error: str | None = None
    right_offset_ms: dict | None = None

    @property
    def fps_out(self) -> float:
        return self.frames_out / self.seconds if self.seconds > 0 else 0.0

    def to_json(self) -> dict:
        return {"frames_in": self.frames_in, "frames_out": self.frames_out, "skipped": self.skipped,
                "dropped": self.dropped,
                "corrupt": self.corrupt, "processing_errors": self.processing_errors,
                "reconnects": self.reconnects, "seconds": round(self.seconds, 3),
                "fps_out": round(self.fps_out, 2), "latency_ms": self.latency_ms,
                "detect_latency_ms": self.detect_latency_ms,
                "events": [[round(t, 3), e] for t, e in self.events],
                "output_dropped": self.output_dropped, "recorder": self.recorder, "audio": self.audio,
                "error": self.error, "right_offset_ms": self.right_offset_ms}


class _Captured:
    """A frame crossing from the capture thread, with its capture instant on the monotonic clock
    (and, past the depth thread, its depth map and the ms it took)."""

    __slots__ = ("frame", "t_capture", "depth", "depth_ms")

    def __init__(self, frame: StereoFrame, t_capture: float) -> None:
        self.frame, self.t_capture = frame, t_capture
        self.depth, self.depth_ms = None, 0.0


class LivePipeline:
    """Runs ``processor`` on ``source`` in real time with bounded queues and output threads.

    source: a FrameSource.  processor: ``.process(StereoFrame) -> FrameResult`` (FrameProcessor).
    mapper: ``.update(objects, t_s) -> scene`` (SoundMapper) or None; audio: ``.submit(scene)``,
    ``.status(event)`` (LiveAudio) or None; haptics: ``.send(scene)`` or None; recorder: a
    :class:`casnav.pipeline.recorder.Recorder` (started here) or None; preview: ``.write(frame,
    result)`` and ``.close()`` or None; detections_path: write ``detections.jsonl`` lines there;
    on_result: callable(result) called in the processing thread (keep it cheap).
    """

    def __init__(self, source, processor, params: LiveParams = LiveParams(), *, mapper=None, audio=None,
                 haptics=None, recorder=None, preview=None, detections_path: str | Path | None = None,
                 on_result: Callable[[FrameResult], None] | None = None, clock=time.monotonic) -> None:
        self.source, self.processor, self.params = source, processor, params
        self.mapper, self.audio, self.haptics = mapper, audio, haptics
        self.recorder, self.preview, self.on_result = recorder, preview, on_result
        self.detections_path = None if detections_path is None else Path(detections_path)
        self.clock = clock
        self.stop_event = threading.Event()
        self.done = threading.Event()         # processing finished (end of stream, stop or fatal)
        self.capture_q = LatestQueue(params.capture_queue_size, "capture")
        self.pipelined = bool(params.pipelined) and hasattr(processor, "depth_stage")
        self.stage_q = LatestQueue(params.stage_queue_size, "stage")
        self._out_qs: dict[str, LatestQueue] = {}
        self.sound_ms = LatencyMeter(params.latency_window, "capture->sound")
        self.detect_ms = LatencyMeter(params.latency_window, "capture->detection")
        self.offset_ms = LatencyMeter(params.latency_window, "right-left capture")  # (not a latency: a meter)
        self.stats = LiveStats()
        self._threads: list[threading.Thread] = []
        self._state_lock = threading.Lock()
        self._camera_ok = True
        self._overloaded = False
        self._last_frame_t = clock()
        self._t0 = clock()
        self._window: deque = deque()  # (frames offered for analysis, dropped) at recent processed frames
        # the same thinning to the analysis rate as a replay (processors without a config: every frame)
        cfg = getattr(processor, "config", None)
        self.gate = FrameGate(cfg.motion.analysis_fps if cfg is not None and cfg.motion is not None else 0.0)
        self._expected_size = None if source.rig is None else tuple(source.rig.image_size)
        self._audio_failed = False
        self._haptics_failed = False

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> "LivePipeline":
        self._t0 = self._last_frame_t = self.clock()
        if self.recorder is not None:
            self.recorder.start()
        outputs = []
        if self.mapper is not None or self.audio is not None:
            outputs.append(("sound", self._sound_loop))
            if self.haptics is not None:
                self._out_qs["haptics"] = LatestQueue(self.params.output_queue_size, "haptics")
                self._spawn("haptics", self._haptics_loop)
        if self.detections_path is not None:
            outputs.append(("detections", self._detections_loop))
        if self.preview is not None:
            outputs.append(("preview", self._preview_loop))
        for name, fn in outputs:
            size = self.params.record_queue_size if name == "detections" else self.params.output_queue_size
            self._out_qs[name] = LatestQueue(size, name)
            self._spawn(name, fn)
        self._spawn("process", self._process_loop)
        if self.pipelined:
            self._spawn("depth", self._depth_loop)
        self._spawn("capture", self._capture_loop)
        return self

    def _spawn(self, name: str, fn) -> None:
        t = threading.Thread(target=self._guard(name, fn), name=f"casnav-{name}", daemon=True)
        self._threads.append(t)
        t.start()

    def _guard(self, name: str, fn):
        def run():
            try:
                fn()
            except Exception as e:  # a thread dying must stop the app audibly, not hang it
                log.exception("%s thread failed", name)
                self.stats.error = f"{name}: {type(e).__name__}: {e}"
                self.stop_event.set()
                self.done.set()
        return run

    def stop(self) -> LiveStats:
        """Stop every thread (within ``params.shutdown_timeout_s``), close outputs; returns the stats."""
        self.stop_event.set()
        deadline = self.clock() + self.params.shutdown_timeout_s
        try:
            self.source.close()
        except Exception:  # closing a lost device may fail; it is being abandoned anyway
            log.debug("source close failed", exc_info=True)
        self.capture_q.close()
        self.stage_q.close()
        for t in self._threads:
            t.join(timeout=max(0.0, deadline - self.clock() - 0.1))
        for q in self._out_qs.values():
            q.close()
        for t in self._threads:
            t.join(timeout=max(0.0, deadline - self.clock() - 0.1))
        stuck = [t.name for t in self._threads if t.is_alive()]
        if stuck:
            log.warning("threads still busy at shutdown (abandoned): %s", ", ".join(stuck))
        if self.recorder is not None:
            self.recorder.stop(timeout_s=max(0.05, deadline - self.clock()))
        if self.preview is not None:
            try:
                self.preview.close()
            except Exception:
                log.exception("preview close failed")
        log.info("pipeline stopped in %.0f ms", 1e3 * (self.clock() - deadline + self.params.shutdown_timeout_s))
        return self.summary()

    def run(self, seconds: float | None = None, progress: Callable[[LiveStats], None] | None = None,
            progress_interval_s: float = 1.0) -> LiveStats:
        """start(), wait for the end of the stream, ``seconds`` or ``stop_event``, then stop().
        ``progress(stats)`` is called about every ``progress_interval_s`` meanwhile."""
        self.start()
        end = None if seconds is None else self.clock() + seconds
        next_progress = self.clock() + progress_interval_s
        try:
            while not self.stop_event.is_set() and not self.done.is_set():
                now = self.clock()
                if end is not None and now >= end:
                    break
                if progress is not None and now >= next_progress:
                    next_progress = now + progress_interval_s
                    progress(self.summary())
                self.stop_event.wait(self.params.poll_interval_s)
        finally:
            stats = self.stop()
        return stats

    def summary(self) -> LiveStats:
        s = self.stats
        s.seconds = self.clock() - self._t0
        s.dropped = self._dropped()
        s.detect_latency_ms = self.detect_ms.summary()
        s.latency_ms = self.sound_ms.summary() if "sound" in self._out_qs else s.detect_latency_ms
        s.output_dropped = {k: q.dropped for k, q in self._out_qs.items()}
        offsets = self.offset_ms.summary()
        s.right_offset_ms = offsets if offsets["count"] and offsets["max"] > 0 else None
        if self.recorder is not None:
            s.recorder = self.recorder.summary()
        return s

    # ------------------------------------------------------------------ status
    def _event(self, name: str) -> None:
        self.stats.events.append((self.clock() - self._t0, name))
        log.warning("status: %s", name.replace("_", " "))
        for out in (self.audio, self.haptics):
            if out is not None and hasattr(out, "status"):
                try:
                    out.status(name)
                except Exception:
                    log.exception("status output failed (continuing without it)")

    def _set_camera(self, ok: bool) -> None:
        with self._state_lock:
            if ok == self._camera_ok:
                return
            self._camera_ok = ok
        self._event(CAMERA_BACK if ok else CAMERA_LOST)

    # ------------------------------------------------------------------ threads
    def _capture_loop(self) -> None:
        p = self.params
        attempts = 0
        while not self.stop_event.is_set():
            try:
                for frame in self.source:
                    if self.stop_event.is_set():
                        return
                    now = self.clock()
                    t_cap = frame.t_s if self.source.clock_is_monotonic else now
                    self.stats.frames_in += 1
                    self._last_frame_t = now
                    self._set_camera(True)
                    try:
                        check_frame(frame, self._expected_size, self.source.name)
                    except CorruptFrame as e:
                        self.stats.corrupt += 1
                        log.warning("dropped corrupt frame: %s", e)
                        continue
                    if self._expected_size is None:
                        self._expected_size = frame.size
                    if self.recorder is not None:
                        self.recorder.submit(frame)  # (every frame: a recording keeps the camera's rate)
                    if not self.gate.take(frame.t_s):
                        self.stats.skipped += 1
                        continue
                    self.capture_q.put(_Captured(frame, t_cap))
                log.info("%s: end of stream", self.source.name)
                self.capture_q.close()
                return
            except SourceLost as e:
                log.warning("%s", e)
                self._set_camera(False)
            # retry until the camera is back (or we give up)
            while not self.stop_event.is_set():
                self.stop_event.wait(p.reconnect_interval_s)
                if self.stop_event.is_set():
                    return
                try:
                    self.source.reopen()
                    self.gate.reset()
                    self.stats.reconnects += 1
                    attempts = 0
                    log.warning("%s: reopened", self.source.name)
                    break
                except DeviceError as e:
                    attempts += 1
                    log.info("reconnect attempt %d failed: %s", attempts, e)
                    if p.reconnect_max_attempts and attempts >= p.reconnect_max_attempts:
                        raise DeviceError(f"{self.source.name}: camera still lost after {attempts} "
                                          "attempts; check the cable and restart") from None

    def _dropped(self) -> int:
        """Frames discarded unprocessed: at the capture queue and between the two stages."""
        return self.capture_q.dropped + self.stage_q.dropped

    def _next_captured(self):
        """The next captured frame (None: stop or end of stream); notices a silent camera."""
        p = self.params
        while True:
            try:
                item = self.capture_q.get(p.poll_interval_s)
            except TimeoutError:
                if self.stop_event.is_set():
                    return None
                if self.stats.frames_in and self.clock() - self._last_frame_t > p.frame_timeout_s:
                    self._set_camera(False)  # (armed from the first frame: devices take time to start)
                continue
            except QueueClosed:
                return None
            return None if self.stop_event.is_set() else item

    def _next_staged(self):
        """The next frame with its depth from the depth thread (None: stop or end of stream)."""
        while True:
            try:
                item = self.stage_q.get(self.params.poll_interval_s)
            except TimeoutError:
                if self.stop_event.is_set():
                    return None
                continue
            except QueueClosed:
                return None
            return None if self.stop_event.is_set() else item

    def _depth_loop(self) -> None:
        try:
            while (item := self._next_captured()) is not None:
                try:
                    item.depth, item.depth_ms = self.processor.depth_stage(item.frame)
                except CasnavError as e:
                    self.stats.processing_errors += 1
                    log.error("frame %d not processed: %s", item.frame.index, e)
                    continue
                self.stage_q.put(item)
        finally:
            self.stage_q.close()

    def _process_loop(self) -> None:
        try:
            while True:
                item = self._next_staged() if self.pipelined else self._next_captured()
                if item is None:
                    return
                frame = item.frame
                try:
                    if self.pipelined:
                        result = self.processor.motion_stage(frame, item.depth, item.depth_ms)
                    else:
                        result = self.processor.process(frame)
                except CasnavError as e:
                    self.stats.processing_errors += 1
                    log.error("frame %d not processed: %s", frame.index, e)
                    continue
                now = self.clock()
                lat_ms = (now - item.t_capture) * 1e3
                self.detect_ms.add(lat_ms)
                self.offset_ms.add(abs(frame.right_offset_s) * 1e3)
                result = replace(result, latency_ms=lat_ms)
                self.stats.frames_out += 1
                self._check_overload()
                if result.status is not None:  # the camera sees nothing, or again (casnav.motion.view)
                    self._event(result.status)
                if self.on_result is not None:
                    self.on_result(result)
                for name, q in self._out_qs.items():
                    if name != "haptics":
                        q.put((item, result))
        finally:
            for name, q in self._out_qs.items():
                if name != "haptics":
                    q.close()
            self.done.set()

    def _check_overload(self) -> None:
        p = self.params
        n = p.overload_window_frames
        in1, d1 = self.stats.frames_in - self.stats.skipped, self._dropped()
        w = self._window
        w.append((in1, d1))
        while len(w) > 2 and in1 - w[1][0] >= n:  # keep just over the last n captured frames
            w.popleft()
        in0, d0 = w[0]
        if in1 - in0 < n:
            return
        ratio = (d1 - d0) / (in1 - in0)
        if not self._overloaded and ratio > p.overload_drop_ratio:
            self._overloaded = True
            self._event(OVERLOAD)
        elif self._overloaded and ratio < p.recover_drop_ratio:
            self._overloaded = False
            self._event(RECOVERED)

    def _drain(self, name: str):
        q = self._out_qs[name]
        while True:
            try:
                yield q.get(self.params.poll_interval_s)
            except TimeoutError:
                continue
            except QueueClosed:
                return

    def _sound_loop(self) -> None:
        hq = self._out_qs.get("haptics")
        try:
            for item, result in self._drain("sound"):
                scene = self.mapper.update(result.objects, result.t_s) if self.mapper is not None else None
                if self.audio is not None and scene is not None and not self._audio_failed:
                    try:
                        self.audio.submit(scene)
                    except Exception as e:
                        self._audio_failed = True
                        log.error("audio output failed (%s); continuing without sound", e)
                self.sound_ms.add((self.clock() - item.t_capture) * 1e3)
                if hq is not None and scene is not None:
                    hq.put(scene)
        finally:
            if hq is not None:
                hq.close()

    def _haptics_loop(self) -> None:
        for scene in self._drain("haptics"):
            try:
                self.haptics.send(scene)
            except Exception as e:
                if not self._haptics_failed:
                    log.error("haptics output failed (%s); continuing", e)
                self._haptics_failed = True

    def _detections_loop(self) -> None:
        self.detections_path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.detections_path, "w") as f:
            for _item, result in self._drain("detections"):
                f.write(json.dumps(result.to_json()) + "\n")
                f.flush()

    def _preview_loop(self) -> None:
        for item, result in self._drain("preview"):
            self.preview.write(item.frame, result)


class PreviewWriter:
    """Annotated preview video (``casnav.viz``) of the live results, at most ``fps`` frames/s of
    capture time (0 = every result)."""

    def __init__(self, path: str | Path, fps: float, source_fps: float) -> None:
        from casnav.viz.video import VideoOut

        self.fps = float(fps)
        self._out = VideoOut(path, self.fps if self.fps > 0 else source_fps)
        self._last_t: float | None = None

    def write(self, frame: StereoFrame, result: FrameResult) -> None:
        from casnav.viz.annotate import annotate

        if self.fps > 0 and self._last_t is not None and frame.t_s - self._last_t < 1.0 / self.fps - 1e-9:
            return
        self._last_t = frame.t_s
        self._out.write(annotate(frame, result))

    def close(self) -> None:
        self._out.close()


WARMUP_FRAMES = 12  # synthetic frames a throwaway processor runs before going live: enough for a mover
# to be flagged, confirmed and masked, so every kernel of the default pipeline has run (two frames
# left the motion refits, the ground plane and the mask growth to compile during the live run:
# after a fresh install or an update, ~100 s of overload before the first sound)
WARMUP_FAR_DISPARITY_PX = 2  # the warm-up scene: a textured wall at this disparity above a textured
# floor (the ground plane seen from the configured camera height) ...
WARMUP_MOVER_DISPARITY_PX = 8  # ... and a nearer textured square moving right across them
WARMUP_MOVER_PX = 48  # side of the square, px (at most a third of the image)
WARMUP_BLUR_PX = 1.5  # Gaussian blur of the random textures (corners LK can track)


def warm_up_frames(rig, camera_height_m: float, frames: int = WARMUP_FRAMES, seed: int = 0):
    """The warm-up scene as StereoFrames of ``rig``'s size: a random texture drifting 1 px per
    frame to the left (the camera turning), a wall at WARMUP_FAR_DISPARITY_PX above the floor
    whose disparity grows as baseline · (y − cy) / camera_height_m below the horizon, and a square
    of another texture moving 2 px per frame to the right at WARMUP_MOVER_DISPARITY_PX (an object
    moving by itself); ``disparity_px`` is given (for depth method "device")."""
    import cv2
    import numpy as np

    rng = np.random.default_rng(seed)
    width, height = rig.image_size
    rows = np.arange(height, dtype=np.float64)
    scene = np.maximum(WARMUP_FAR_DISPARITY_PX, rig.baseline_m * (rows - rig.cy) / camera_height_m)
    shift = np.rint(scene).astype(np.int64)  # the right view's shift of each row, px
    md = WARMUP_MOVER_DISPARITY_PX
    side = max(8, min(WARMUP_MOVER_PX, width // 3, height // 3))

    def texture(h, w):
        t = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), WARMUP_BLUR_PX)
        return cv2.normalize(t, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)

    back = texture(height, width + frames + int(shift.max()) + 2)
    mover = texture(side, side)
    y0 = (height - side) // 2
    with_mover = width >= side + 2 * md and height >= side  # (an image too small for it: the background only)
    out = []
    for i in range(frames):
        x0 = max(md, min(width // 4 + 2 * i, width - side - md))
        left = np.ascontiguousarray(back[:, i:i + width])
        right = np.empty_like(left)
        for y in range(height):
            right[y] = back[y, i + shift[y]:i + shift[y] + width]
        disparity = np.repeat(shift.astype(np.float32)[:, None], width, axis=1)
        if with_mover:
            left[y0:y0 + side, x0:x0 + side] = mover
            right[y0:y0 + side, x0 - md:x0 - md + side] = mover
            disparity[y0:y0 + side, x0:x0 + side] = md
        out.append(StereoFrame(i, i / 30.0, left, right, disparity_px=disparity))
    return out


def warm_up(rig, config, frames: int = WARMUP_FRAMES, seed: int = 0,
            stop_event: threading.Event | None = None) -> None:
    """Run a throwaway FrameProcessor on a short synthetic scene of ``rig``'s size with a mover
    in it (``warm_up_frames``), so numba kernels are loaded (or compiled) before the first real
    frame arrives (stops early when ``stop_event`` is set)."""
    from casnav.pipeline.process import FrameProcessor

    proc = FrameProcessor(rig, config, seed=seed)
    try:
        for frame in warm_up_frames(rig, config.objects.camera_height_m, frames, seed):
            if stop_event is not None and stop_event.is_set():
                return
            proc.process(frame)
    finally:
        proc.close()


def run_live(source, config=None, *, record: str | Path | None = None, preview: str | Path | None = None,
             audio_device=None, audio: bool = True, haptics_port: str | None = None,
             seconds: float | None = None, detections_path: str | Path | None = None,
             stop_event: threading.Event | None = None, overwrite: bool = False,
             processor=None, seed: int = 0, warmup: bool = True,
             progress: Callable[[LiveStats], None] | None = None) -> LiveStats:
    """The wearable app: run ``source`` (a FrameSource) live with every configured output.

    config: casnav.config.Config (defaults if None). record: clip folder to record into (it also
    gets ``detections.jsonl``). preview: annotated video file. audio_device: PortAudio device
    (None = default); audio=False runs without an audio stream (the sound mapping still runs and
    is timed). haptics_port: serial port of the vibration belt. seconds: stop after this long.
    stop_event: set it (e.g. from a signal handler) to stop within ``live.shutdown_timeout_s``.
    processor: a FrameProcessor-like object (default: ``FrameProcessor(source.rig, config)``).
    warmup: first run :func:`warm_up` (only with the default processor).
    progress: callable(LiveStats) about once a second while running.
    """
    from casnav.config import Config
    from casnav.sound.mapping import SoundMapper

    cfg = config if config is not None else Config()
    rig = source.rig
    if rig is None:
        raise CasnavError(f"{source.name}: raw (uncalibrated) frames cannot be processed; "
                          "give a calibration or use a rectified source")
    if cfg.depth.method == "device" and not getattr(source, "with_disparity", False):
        raise CasnavError(f"{source.name}: depth method 'device' needs a camera that computes "
                          "disparity itself; open the OAK-D with oak:?disparity=1 or set "
                          "[depth] method = \"bt-dp\"")
    own_processor = processor is None
    if own_processor:
        from casnav.pipeline.process import FrameProcessor

        if warmup:
            warm_up(rig, cfg, seed=seed, stop_event=stop_event)
        processor = FrameProcessor(rig, cfg, seed=seed)
    mapper = SoundMapper(rig, cfg.sound)
    out_audio = None
    if audio:
        from casnav.sound.live import LiveAudio

        out_audio = LiveAudio(cfg.sound, device=audio_device).start()
        if not out_audio.available:
            log.warning("running without sound: %s", out_audio.reason)
    haptics = None
    if haptics_port:
        from casnav.haptics.serial_out import HapticsOutput

        haptics = HapticsOutput(haptics_port, cfg.haptics)
    recorder = None
    if record is not None:
        from casnav.pipeline.recorder import Recorder

        recorder = Recorder(record, source.fps, rig, source=source.name, min_free_mb=cfg.live.min_free_mb,
                            queue_size=cfg.live.record_queue_size, overwrite=overwrite)
        if detections_path is None:
            detections_path = Path(record) / "detections.jsonl"
    prev = PreviewWriter(preview, cfg.live.preview_fps, source.fps) if preview is not None else None
    pipe = LivePipeline(source, processor, cfg.live, mapper=mapper, audio=out_audio, haptics=haptics,
                        recorder=recorder, preview=prev, detections_path=detections_path)
    if stop_event is not None:
        pipe.stop_event = stop_event
    try:
        stats = pipe.run(seconds, progress=progress)
        if out_audio is not None:
            stats.audio = {"available": bool(out_audio.available), "device": out_audio.device_name,
                           "callbacks": int(out_audio.callbacks), "reason": out_audio.reason,
                           "output_latency_ms": round(1e3 * out_audio.output_latency_s, 2)}
        return stats
    finally:
        t_close = time.monotonic()
        if out_audio is not None:
            out_audio.stop()
        if haptics is not None:
            try:
                haptics.close()
            except Exception:
                log.exception("haptics close failed")
        if own_processor:
            processor.close()
        log.info("outputs closed in %.0f ms", 1e3 * (time.monotonic() - t_close))
