"""Two UVC cameras, or one side-by-side UVC stereo camera, through OpenCV.

Each camera is read by its own grabber thread that stamps every image with ``time.monotonic()``
when ``read()`` returns; :class:`PairingBuffer` pairs left and right images by those timestamps
and reports the pairing error. Raw pairs are rectified with a calibration file (``calib/*.yaml``,
``Rig.load(...).rectify``); ``raw=True`` skips rectification (for recording calibration shots).
Devices are given as indices (``/dev/videoN``) or, for tests, as paths of video files (a file that
ends ends the stream; a camera that stops delivering raises ``SourceLost``).
"""

from __future__ import annotations

import collections
import threading
import time
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from casnav.errors import CalibrationError, DeviceError
from casnav.pipeline.latency import LatencyMeter
from casnav.rig import Rig
from casnav.sources.base import SourceBase, SourceLost
from casnav.types import StereoFrame

MAX_PAIR_ERROR_S = 0.012    # left/right capture times further apart than this are not paired, s
PAIR_BUFFER = 4             # images kept per side while waiting for a partner
READ_TIMEOUT_S = 1.0        # a camera silent for this long is lost, s
CAMERA_FPS = 30.0           # frame rate requested from cameras when none is given


class PairingBuffer:
    """Pairs two timestamped streams: each left image is matched to the right image closest in time.

    push(side, t_s, image) with side "left"/"right"; pop() -> (t_left_s, left, t_right_s, right) or
    None when no pair is ready yet. A left image whose closest right partner is further than
    ``max_error_s`` away (with no better one still possible) is discarded and counted in
    ``unpaired``; ``errors_ms`` meters |t_left - t_right| of the pairs made.
    """

    def __init__(self, max_error_s: float = MAX_PAIR_ERROR_S, keep: int = PAIR_BUFFER) -> None:
        self.max_error_s = float(max_error_s)
        self.sides = {"left": collections.deque(maxlen=keep), "right": collections.deque(maxlen=keep)}
        self.unpaired = 0
        self.errors_ms = LatencyMeter(name="pairing error")

    def push(self, side: str, t_s: float, image: np.ndarray) -> None:
        self.sides[side].append((float(t_s), image))

    def pop(self):
        L, R = self.sides["left"], self.sides["right"]
        while L and R:
            tl, left = L[0]
            j = int(np.argmin([abs(tr - tl) for tr, _ in R]))
            tr, right = R[j]
            err = abs(tr - tl)
            if err <= self.max_error_s:
                L.popleft()
                for _ in range(j + 1):
                    R.popleft()
                self.errors_ms.add(err * 1e3)
                return tl, left, tr, right
            if R[-1][0] < tl:      # all right images are older: a closer one may still come
                return None
            L.popleft()            # rights exist after tl but none close enough: left is orphaned
            self.unpaired += 1
        return None


class _Grabber(threading.Thread):
    """Reads one cv2.VideoCapture as fast as it delivers; calls ``sink(t_s, image)`` per image."""

    def __init__(self, cap: cv2.VideoCapture, sink, name: str) -> None:
        super().__init__(name=f"grab-{name}", daemon=True)
        self.cap, self.sink = cap, sink
        self.stop = threading.Event()
        self.last_ok_s = time.monotonic()
        self.ended = False

    def run(self) -> None:
        while not self.stop.is_set():
            ok, img = self.cap.read()
            t = time.monotonic()
            if not ok:
                self.ended = True
                return
            self.last_ok_s = t
            self.sink(t, img)


def _to_gray(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img


def _device(spec: str):
    spec = spec.strip()
    return int(spec) if spec.isdigit() else spec


class OpenCVStereoSource(SourceBase):
    """Stereo from OpenCV captures.

    devices: ("0", "1") two cameras (left, right), or ("0",) one side-by-side camera whose left
        half is the left image. Indices or video-file paths.
    calib: calibration file (Rig.load); required unless ``raw``. Its image_size is requested
        from the cameras.
    fps: frame rate requested from the cameras; gray: convert BGR to grayscale.
    """

    def __init__(self, devices: tuple[str, ...], *, calib: str | Path | None = None, raw: bool = False,
                 fps: float | None = None, gray: bool = True,
                 max_pair_error_s: float = MAX_PAIR_ERROR_S) -> None:
        if len(devices) not in (1, 2):
            raise DeviceError(f"OpenCV stereo needs one side-by-side or two cameras, got {devices!r}")
        self.devices = tuple(_device(d) for d in devices)
        self.side_by_side = len(devices) == 1
        kind = "sbs" if self.side_by_side else "uvc"
        self.name = f"{kind}:{','.join(str(d) for d in self.devices)}"
        self.raw_rig: Rig | None = None
        if not raw:
            if calib is None:
                raise CalibrationError(f"{self.name}: a calibration file is needed to rectify the cameras "
                                       "(--calib calib/<rig>.yaml, made by `casnav calibrate`), or use raw "
                                       "frames for recording calibration shots")
            self.raw_rig = Rig.load(calib)
            if not self.raw_rig.is_rectified:
                self.raw_rig = Rig.rectify_calibration(self.raw_rig.image_size, self.raw_rig.K1, self.raw_rig.D1,
                                                       self.raw_rig.K2, self.raw_rig.D2, self.raw_rig.R,
                                                       self.raw_rig.T)
        self.rig = self.raw_rig
        self.fps = float(fps or CAMERA_FPS)
        self.gray = gray
        self.clock_is_monotonic = True
        self.pairing = PairingBuffer(max_pair_error_s)
        self._cond = threading.Condition()
        self._index = 0
        self._caps: list[cv2.VideoCapture] = []
        self._grabbers: list[_Grabber] = []
        self._open()

    # -------------------------------------------------------------- device handling
    def _open(self) -> None:
        caps = []
        for d in self.devices:
            cap = cv2.VideoCapture(d)
            if not cap.isOpened():
                for c in caps:
                    c.release()
                raise DeviceError(f"{self.name}: cannot open camera {d!r} (is it plugged in? "
                                  "list cameras with `v4l2-ctl --list-devices`)")
            if isinstance(d, int):
                if self.raw_rig is not None:
                    w, h = self.raw_rig.image_size
                    cap.set(cv2.CAP_PROP_FRAME_WIDTH, w * (2 if self.side_by_side else 1))
                    cap.set(cv2.CAP_PROP_FRAME_HEIGHT, h)
                cap.set(cv2.CAP_PROP_FPS, self.fps)
                cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)
            caps.append(cap)
        self._caps = caps
        self.pairing = PairingBuffer(self.pairing.max_error_s)
        if self.side_by_side:
            sinks = [self._push_sbs]
        else:
            sinks = [lambda t, im: self._push("left", t, im), lambda t, im: self._push("right", t, im)]
        self._grabbers = [_Grabber(c, s, str(d)) for c, s, d in zip(caps, sinks, self.devices)]
        for g in self._grabbers:
            g.start()

    def _push(self, side: str, t_s: float, img: np.ndarray) -> None:
        with self._cond:
            self.pairing.push(side, t_s, img)
            self._cond.notify()

    def _push_sbs(self, t_s: float, img: np.ndarray) -> None:
        half = img.shape[1] // 2
        with self._cond:
            self.pairing.push("left", t_s, img[:, :half])
            self.pairing.push("right", t_s, img[:, half: 2 * half])
            self._cond.notify()

    def _release(self) -> None:
        for g in self._grabbers:
            g.stop.set()
        for g in self._grabbers:
            g.join(timeout=READ_TIMEOUT_S)
        for c in self._caps:
            c.release()
        self._grabbers, self._caps = [], []

    # -------------------------------------------------------------- iteration
    def _make(self, tl, left, tr, right) -> StereoFrame:
        if self.gray:
            left, right = _to_gray(left), _to_gray(right)
        if self.raw_rig is not None:
            left, right = self.raw_rig.rectify(np.ascontiguousarray(left), np.ascontiguousarray(right))
        # (two free-running cameras: the right image's own capture time, for casnav.stereo.desync;
        # a side-by-side camera gives one image, tr == tl)
        f = StereoFrame(self._index, tl, np.ascontiguousarray(left), np.ascontiguousarray(right),
                        right_offset_s=float(tr) - float(tl))
        self._index += 1
        return f

    def __iter__(self) -> Iterator[StereoFrame]:
        while self._grabbers:
            with self._cond:
                pair = self.pairing.pop()
                if pair is None:
                    files = all(isinstance(d, str) for d in self.devices)
                    if files and all(g.ended for g in self._grabbers):
                        return  # every video file ended and nothing more can pair
                    if not files and any(g.ended for g in self._grabbers):
                        raise SourceLost(f"{self.name}: camera stopped delivering frames (unplugged?)")
                    if not files and time.monotonic() - min(g.last_ok_s for g in self._grabbers) > READ_TIMEOUT_S:
                        raise SourceLost(f"{self.name}: no image for {READ_TIMEOUT_S:g} s (unplugged?)")
                    self._cond.wait(0.05)
                    continue
            yield self._make(*pair)

    @property
    def pairing_error_ms(self) -> dict:
        """p50/p95/max of |t_left - t_right| over the pairs made, ms, and the count of unpaired images."""
        return dict(self.pairing.errors_ms.summary(), unpaired=self.pairing.unpaired)

    def reopen(self) -> None:
        self._release()
        self._open()

    def close(self) -> None:
        self._release()
