"""Stereo clips (``../shared/spec/clip-format.md``, v1): the reader, the writer and ``open_clip``.

Layout of a clip folder::

    meta.json  calib.yaml  timestamps.csv  left/NNNNNN.png  right/NNNNNN.png
    gt/disparity/NNNNNN.png  gt/moving/NNNNNN.png  gt/objects.jsonl   (gt optional)

Crash safety of ``ClipWriter``: frames are committed one at a time in this order: the PNGs (each
written to a temporary name, then renamed), the objects.jsonl line, the timestamps.csv row
(appended and flushed), and last ``meta.json`` rewritten atomically with the new frame count.
``meta.json["frames"]`` is therefore the number of committed frames, every one of which is
complete on disk. While the writer is open, ``meta.json`` carries ``"recording": true`` (a key of
ours; readers ignore unknown keys); ``close()`` sets it to false. A writer killed with SIGKILL
leaves ``"recording": true`` and at most one uncommitted frame after the last committed one (some
of its PNGs, possibly its objects/timestamps line): readers and the validator ignore that tail,
and ``casnav.io.repair.repair_clip`` (``casnav clip repair``) closes such a clip for good.
An exception (or SIGINT/SIGTERM with ``install_signal_handlers=True``) never leaves a tail: the
writer removes the partial frame before the clip is closed.
"""

from __future__ import annotations

import errno
import json
import math
import os
import shutil
import signal
import threading
from pathlib import Path
from typing import Iterator

import numpy as np

from casnav.errors import CalibrationError, CasnavError, ClipFormatError
from casnav.io.gt_codec import decode_disparity, encode_disparity, objects_line, parse_objects_line
from casnav.io.png import (TMP_PREFIX, encode_png, frame_name, fsync_dir, read_image, sync_file_data,
                           write_atomic)
from casnav.rig import Rig
from casnav.types import FrameGT, GTObject, StereoFrame

CLIP_FORMAT = "casnav-clip"
CLIP_VERSION = 1
META_KEYS = ("format", "version", "fps", "frames", "width", "height", "rectified")
TIMESTAMPS_HEADER = "frame,t_s"
RECORDING_KEY = "recording"  # our own meta.json key: true while a ClipWriter is open
DEFAULT_PNG_COMPRESSION = 1  # zlib level 0..9: 1 is fast enough for live recording
CLIP_ENTRIES = ("meta.json", "calib.yaml", "timestamps.csv", "right_timestamps.csv", "left", "right", "gt")
# A file of ours (the spec lets writers add files): the right images' capture times, "frame,t_s" as
# timestamps.csv, written only for an unsynchronised pair (StereoFrame.right_offset_s != 0 for some
# frame; the rows before the first such frame get the left's time). Without it, a pair is synchronised.
RIGHT_TIMESTAMPS = "right_timestamps.csv"


class DiskFullError(CasnavError):
    """The disk (nearly) filled while writing a clip; the clip was closed cleanly before raising."""


# ============================================================================ common reader API
class ClipBase:
    """What every clip reader offers (casnav clips, KITTI raw drives, KITTI scene flow scenes).

    path: the folder it reads.  meta: dict (for a casnav clip, meta.json).
    fps: float, frames per second.  rig: Rig of the *rectified* frames it yields.
    size: (width, height) px of the yielded frames.  timestamps: (N,) float64, seconds.
    has_gt: whether frames carry ``gt`` (FrameGT).
    Subclasses implement ``frame(i)``; ``gt_objects(i)`` returns per-object GT or None.
    """

    path: Path
    meta: dict
    fps: float
    rig: Rig
    size: tuple[int, int]
    timestamps: np.ndarray
    has_gt: bool
    source: str = ""
    rectified_on_read: bool = False  # True when frames are rectified from raw images on read

    def __len__(self) -> int:
        return int(len(self.timestamps))

    def __iter__(self) -> Iterator[StereoFrame]:
        for i in range(len(self)):
            yield self.frame(i)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last frame plus one frame interval, seconds."""
        n = len(self)
        if n == 0:
            return 0.0
        return float(self.timestamps[-1] - self.timestamps[0]) + 1.0 / self.fps

    def _check_index(self, i: int) -> int:
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"{self.path}: frame {i} out of range (clip has {n} frames)")
        return i % n

    def frame(self, i: int) -> StereoFrame:  # pragma: no cover - abstract
        raise NotImplementedError

    def gt_objects(self, i: int) -> tuple[GTObject, ...] | None:
        return None

    def info(self) -> dict:
        """Summary for ``casnav clip info``: frames, fps, size, duration, geometry, gt, source."""
        r = self.rig
        off = np.abs(getattr(self, "right_offsets_s", np.zeros(0))) * 1e3  # (casnav clips: right_timestamps.csv)
        unsync = {"median": float(np.median(off)), "max": float(off.max())} if off.size and off.max() > 0 else None
        return {"path": str(self.path), "kind": type(self).__name__, "frames": len(self),
                "fps": self.fps, "width": self.size[0], "height": self.size[1],
                "duration_s": self.duration_s, "rectified_on_read": self.rectified_on_read,
                "f_px": r.f_px, "cx": r.cx, "cy": r.cy, "baseline_m": r.baseline_m,
                "has_gt": self.has_gt, "source": self.source, "right_offset_ms": unsync}


# ============================================================================ reader
def read_meta(path: Path) -> dict:
    """meta.json of clip folder ``path`` with its required keys checked (ClipFormatError otherwise)."""
    p = path / "meta.json"
    try:
        meta = json.loads(p.read_text())
    except FileNotFoundError:
        raise ClipFormatError(f"{p}: missing; {path} is not a casnav clip folder") from None
    except (OSError, ValueError) as e:
        raise ClipFormatError(f"{p}: not valid JSON ({e})") from None
    if not isinstance(meta, dict):
        raise ClipFormatError(f"{p}: must hold a JSON object")
    missing = [k for k in META_KEYS if k not in meta]
    if missing:
        raise ClipFormatError(f"{p}: missing key(s) {', '.join(missing)}")
    if meta["format"] != CLIP_FORMAT:
        raise ClipFormatError(f'{p}: "format" is {meta["format"]!r}, expected {CLIP_FORMAT!r}')
    return meta


def read_timestamps(path: Path, name: str = "timestamps.csv") -> list[tuple[str, str]]:
    """Rows of timestamps.csv (or another file ``name`` of that format) as (frame, t_s) strings;
    header checked. ClipFormatError if unusable."""
    p = path / name
    try:
        lines = p.read_text().splitlines()
    except FileNotFoundError:
        raise ClipFormatError(f"{p}: missing") from None
    if not lines or lines[0].strip().lstrip("\ufeff").replace(" ", "") != TIMESTAMPS_HEADER:
        got = lines[0] if lines else "(empty file)"
        raise ClipFormatError(f'{p}: header must be "{TIMESTAMPS_HEADER}", got {got!r}')
    rows = []
    for line in lines[1:]:
        if not line.strip():
            continue
        parts = [s.strip() for s in line.split(",")]
        rows.append((parts[0], parts[1] if len(parts) > 1 else ""))
    return rows


def with_rectification(calib: Rig) -> Rig:
    """``calib`` with R1, R2, P1, P2, Q: as given, or computed by cv2.stereoRectify (zero disparity,
    alpha 0, same image size) when the file has none."""
    if calib.is_rectified:
        return calib
    return Rig.rectify_calibration(calib.image_size, calib.K1, calib.D1, calib.K2, calib.D2, calib.R,
                                   calib.T, alpha=0.0, extra=calib.extra)


def rectified_geometry(calib: Rig) -> Rig:
    """The ideal rectified Rig (f, cx, cy, baseline, size) of a full stereo calibration."""
    calib = with_rectification(calib)
    return Rig.from_rectified(calib.f_px, calib.cx, calib.cy, calib.baseline_m, *calib.image_size)


class Clip(ClipBase):
    """A casnav clip folder (spec v1), read lazily.

    Frames are (H, W) uint8 gray or (H, W, 3) uint8 BGR as stored. Unrectified clips
    (``"rectified": false``) are rectified on read with calib.yaml; ``rig`` is then the rectified
    geometry and ``calib`` the raw calibration. gt: disparity float32 px (NaN unknown), moving ids
    uint16, objects as GTObject tuples; parts absent from gt/ are None.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        if not self.path.is_dir():
            raise ClipFormatError(f"{self.path}: not a folder (expected a casnav clip folder)")
        self.meta = read_meta(self.path)
        self._interrupted = bool(self.meta.get(RECORDING_KEY, False))
        try:
            self.fps = float(self.meta["fps"])
            n = int(self.meta["frames"])
            w, h = int(self.meta["width"]), int(self.meta["height"])
        except (TypeError, ValueError) as e:
            raise ClipFormatError(f"{self.path / 'meta.json'}: bad fps/frames/width/height ({e})") from None
        if not (self.fps > 0) or n < 0:
            raise ClipFormatError(f"{self.path / 'meta.json'}: fps must be > 0 and frames >= 0")
        self.size = (w, h)
        self.source = str(self.meta.get("source", ""))
        self.rectified_on_read = not bool(self.meta["rectified"])
        self.calib = Rig.load(self.path / "calib.yaml")
        if tuple(self.calib.image_size) != self.size:
            raise ClipFormatError(f"{self.path / 'calib.yaml'}: calibration is for "
                                  f"{self.calib.width}x{self.calib.height} but meta.json says {w}x{h}")
        if self.rectified_on_read:
            self.calib = with_rectification(self.calib)
            self.rig = rectified_geometry(self.calib)
        else:
            if not self.calib.is_rectified:
                raise CalibrationError(f"{self.path / 'calib.yaml'}: the clip is rectified but the "
                                       "file lacks R1, R2, P1, P2, Q")
            self.rig = self.calib
        rows = read_timestamps(self.path)
        if len(rows) < n or (len(rows) > n and not self._interrupted):
            raise ClipFormatError(f"{self.path / 'timestamps.csv'}: {len(rows)} rows but meta.json says "
                                  f"{n} frames; run `casnav clip validate {self.path}`")
        try:
            self.timestamps = np.array([float(t) for _, t in rows[:n]], np.float64)
        except ValueError as e:
            raise ClipFormatError(f"{self.path / 'timestamps.csv'}: bad t_s value ({e})") from None
        self.right_offsets_s = self._read_right_offsets(n)
        gt = self.path / "gt"
        self._has_disp = (gt / "disparity").is_dir()
        self._has_moving = (gt / "moving").is_dir()
        self._objects_path = gt / "objects.jsonl"
        self._has_objects = self._objects_path.is_file()
        self.has_gt = self._has_disp or self._has_moving or self._has_objects
        self._objects: list[tuple[GTObject, ...]] | None = None
        self._lock = threading.Lock()

    def _read_right_offsets(self, n: int) -> np.ndarray:
        """(N,) float64 s: right capture time minus left, from right_timestamps.csv (zeros without it)."""
        p = self.path / RIGHT_TIMESTAMPS
        if not p.is_file():
            return np.zeros(n, np.float64)
        rows = read_timestamps(self.path, RIGHT_TIMESTAMPS)
        if len(rows) < n:
            raise ClipFormatError(f"{p}: {len(rows)} rows but the clip has {n} frames; run "
                                  f"`casnav clip validate {self.path}`, or delete the file to read the pair "
                                  "as synchronised")
        try:
            t_right = np.array([float(t) for _, t in rows[:n]], np.float64)
        except ValueError as e:
            raise ClipFormatError(f"{p}: bad t_s value ({e})") from None
        off = t_right - self.timestamps
        if not np.isfinite(off).all():
            raise ClipFormatError(f"{p}: frame {int(np.argmin(np.isfinite(off)))}: capture time is not a number")
        return off

    def _load_objects(self) -> list[tuple[GTObject, ...]]:
        with self._lock:
            if self._objects is None:
                out = []
                lines = [ln for ln in self._objects_path.read_text().splitlines() if ln.strip()]
                for i, line in enumerate(lines[:len(self)]):
                    try:
                        frame, objs = parse_objects_line(line)
                    except (ValueError, KeyError, TypeError) as e:
                        raise ClipFormatError(f"{self._objects_path}: line {i + 1} (frame {i}): {e}") from None
                    if frame != i:
                        raise ClipFormatError(f"{self._objects_path}: line {i + 1} is for frame {frame}, "
                                              f"expected frame {i}")
                    out.append(objs)
                if len(out) < len(self):
                    raise ClipFormatError(f"{self._objects_path}: {len(out)} lines but the clip has "
                                          f"{len(self)} frames")
                self._objects = out
        return self._objects

    def gt_objects(self, i: int) -> tuple[GTObject, ...] | None:
        i = self._check_index(i)
        return self._load_objects()[i] if self._has_objects else None

    def _read_pair(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        left = read_image(self.path / "left" / frame_name(i), i)
        right = read_image(self.path / "right" / frame_name(i), i)
        for side, img in (("left", left), ("right", right)):
            if img.dtype != np.uint8:
                raise ClipFormatError(f"{self.path / side / frame_name(i)} (frame {i}): {img.dtype} "
                                      "image; frames must be 8-bit")
            if (img.shape[1], img.shape[0]) != self.size:
                raise ClipFormatError(f"{self.path / side / frame_name(i)} (frame {i}): image is "
                                      f"{img.shape[1]}x{img.shape[0]} but the clip is "
                                      f"{self.size[0]}x{self.size[1]}")
        if left.shape != right.shape:
            raise ClipFormatError(f"{self.path} frame {i}: left {left.shape} and right {right.shape} differ")
        if self.rectified_on_read:
            left, right = self.calib.rectify(left, right)
        return left, right

    def _read_gt(self, i: int) -> FrameGT | None:
        if not self.has_gt:
            return None
        disp = moving = None
        if self._has_disp:
            disp = decode_disparity(read_image(self.path / "gt" / "disparity" / frame_name(i), i))
        if self._has_moving:
            moving = read_image(self.path / "gt" / "moving" / frame_name(i), i).astype(np.uint16, copy=False)
        return FrameGT(disparity_px=disp, moving_ids=moving, objects=self.gt_objects(i))

    def frame(self, i: int) -> StereoFrame:
        i = self._check_index(i)
        left, right = self._read_pair(i)
        return StereoFrame(index=i, t_s=float(self.timestamps[i]), left=left, right=right,
                           gt=self._read_gt(i), right_offset_s=float(self.right_offsets_s[i]))


def open_clip(path: str | os.PathLike, **kwargs) -> ClipBase:
    """Open a casnav clip, a KITTI raw drive folder or a KITTI scene flow 2015 folder.

    kwargs go to the dataset reader (e.g. ``scene=3`` for scene flow). All share the ClipBase API.
    """
    p = Path(path)
    if (p / "meta.json").is_file():
        return Clip(p, **kwargs)
    from casnav.io import kitti  # late: kitti builds on this module

    if kitti.is_kitti_raw_drive(p):
        return kitti.KittiRawClip(p, **kwargs)
    if kitti.is_kitti_scene_flow(p):
        return kitti.KittiSceneFlowClip(p, **kwargs)
    if not p.exists():
        raise ClipFormatError(f"{p}: no such folder")
    raise ClipFormatError(f"{p}: not a casnav clip (no meta.json), a KITTI raw drive (image_02/data) "
                          "or a KITTI scene flow folder (image_2/NNNNNN_10.png)")


# ============================================================================ writer
class ClipWriter:
    """Write a casnav clip frame by frame, crash-safely (see the module docstring).

    path: clip folder (created; must be empty or absent unless ``overwrite``; with ``overwrite``
        only the clip's own entries are removed).
    fps: nominal frame rate.  rig: calibration written to calib.yaml; its image_size is the frame
        size. ``rectified=True`` needs a rectified rig (P1, P2...).
    min_free_bytes: before each frame, if the disk has less free space than this, the writer closes
        the clip and raises DiskFullError (also raised, after cleanup, when a write hits ENOSPC).
    fsync: fsync files (and the folder) so committed frames also survive power loss.
    install_signal_handlers: on SIGINT/SIGTERM, finish the frame being written, close the clip,
        restore the previous handlers and raise KeyboardInterrupt (SIGINT) or SystemExit(143)
        (SIGTERM). Only from the main thread. Without it the caller must close (``with``).
    meta_extra: further meta.json keys (writers may add their own).
    """

    def __init__(self, path: str | os.PathLike, fps: float, rig: Rig, source: str = "",
                 rectified: bool = True, overwrite: bool = False, *, min_free_bytes: int = 0,
                 fsync: bool = True, png_compression: int = DEFAULT_PNG_COMPRESSION,
                 install_signal_handlers: bool = False, meta_extra: dict | None = None):
        self.path = Path(path)
        if not (float(fps) > 0 and math.isfinite(float(fps))):
            raise ValueError(f"fps must be a positive number, got {fps!r}")
        if rectified and not rig.is_rectified:
            raise CalibrationError("ClipWriter(rectified=True) needs a rectified rig (R1, R2, P1, P2, Q)")
        self.fps = float(fps)
        self.rig = rig
        self.size = (int(rig.width), int(rig.height))
        self.source = source
        self.rectified = bool(rectified)
        self.min_free_bytes = int(min_free_bytes)
        self.fsync = bool(fsync)
        self.png_compression = int(png_compression)
        self.meta_extra = dict(meta_extra or {})
        self.frames_written = 0
        self.closed = False
        self._gt_parts: tuple[bool, bool, bool] | None = None  # disparity, moving, objects
        self._last_t: float | None = None
        self._in_write = False
        self._pending_signal: int | None = None
        self._old_handlers: dict = {}
        self._prepare_folder(overwrite)
        self.rig.save(self.path / "calib.yaml")
        self._ts = open(self.path / "timestamps.csv", "w", newline="\n")
        self._ts.write(TIMESTAMPS_HEADER + "\n")
        self._sync(self._ts)
        self._objects = None
        self._right_ts = None  # right_timestamps.csv, opened at the first unsynchronised frame
        self._write_meta(recording=True)
        if self.fsync:
            fsync_dir(self.path)
        if install_signal_handlers:
            self._install_signal_handlers()

    # ------------------------------------------------------------------ setup / meta
    def _prepare_folder(self, overwrite: bool) -> None:
        p = self.path
        if p.exists() and not p.is_dir():
            raise CasnavError(f"{p}: exists and is not a folder; choose another output path")
        if p.is_dir() and any(p.iterdir()):
            if not overwrite:
                raise CasnavError(f"{p}: folder exists and is not empty; choose another folder or "
                                  "overwrite it (overwrite=True, --overwrite)")
            for name in CLIP_ENTRIES:
                q = p / name
                if q.is_dir():
                    shutil.rmtree(q)
                elif q.exists():
                    q.unlink()
            for q in p.glob(TMP_PREFIX + "*"):  # left by a killed writer
                q.unlink()
        (p / "left").mkdir(parents=True, exist_ok=True)
        (p / "right").mkdir(exist_ok=True)

    def _sync(self, f) -> None:
        f.flush()
        if self.fsync:
            sync_file_data(f.fileno())

    def _write_meta(self, recording: bool) -> None:
        meta = {"format": CLIP_FORMAT, "version": CLIP_VERSION, "fps": self.fps,
                "frames": self.frames_written, "width": self.size[0], "height": self.size[1],
                "rectified": self.rectified, "source": self.source}
        for k, v in self.meta_extra.items():
            meta.setdefault(k, v)
        meta[RECORDING_KEY] = bool(recording)
        write_atomic(self.path / "meta.json", (json.dumps(meta, indent=1) + "\n").encode(), self.fsync)

    # ------------------------------------------------------------------ signals
    def _install_signal_handlers(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            raise RuntimeError("install_signal_handlers=True only works in the main thread")
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old_handlers[sig] = signal.signal(sig, self._on_signal)

    def _restore_signal_handlers(self) -> None:
        for sig, h in self._old_handlers.items():
            signal.signal(sig, h)
        self._old_handlers = {}

    def _on_signal(self, signum, _frame) -> None:
        if self._in_write:
            self._pending_signal = signum  # handled when the frame is committed
        else:
            self._stop_for_signal(signum)

    def _stop_for_signal(self, signum: int) -> None:
        self._pending_signal = None
        self.close()
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise SystemExit(128 + int(signum))

    # ------------------------------------------------------------------ writing
    def _check_frame(self, frame: StereoFrame) -> tuple[bool, bool, bool]:
        i = self.frames_written
        for side in ("left", "right"):
            img = getattr(frame, side)
            if not isinstance(img, np.ndarray) or img.dtype != np.uint8 or img.ndim not in (2, 3) or \
                    (img.ndim == 3 and img.shape[2] != 3):
                raise ClipFormatError(f"{self.path}: frame {i}: {side} image must be (H, W) or (H, W, 3) "
                                      f"uint8, got {getattr(img, 'shape', None)} {getattr(img, 'dtype', None)}")
            h, w = img.shape[:2]
            if (w, h) != self.size:
                why = "the rig's image_size (calib.yaml)" if i == 0 else "frames must not change size"
                raise ClipFormatError(f"{self.path}: frame {i}: {side} image is {w}x{h} but the clip is "
                                      f"{self.size[0]}x{self.size[1]} ({why})")
        if frame.left.shape != frame.right.shape:
            raise ClipFormatError(f"{self.path}: frame {i}: left {frame.left.shape} and right "
                                  f"{frame.right.shape} differ")
        t = float(frame.t_s)
        if not math.isfinite(t) or (self._last_t is not None and t <= self._last_t):
            raise ClipFormatError(f"{self.path}: frame {i}: timestamp {t!r} s is not after the previous "
                                  f"one ({self._last_t!r} s)")
        gt = frame.gt
        parts = (False, False, False) if gt is None else (
            gt.disparity_px is not None, gt.moving_ids is not None, gt.objects is not None)
        if self._gt_parts is not None and parts != self._gt_parts:
            names = ("disparity", "moving", "objects")
            want = [n for n, p in zip(names, self._gt_parts) if p] or ["none"]
            got = [n for n, p in zip(names, parts) if p] or ["none"]
            raise ClipFormatError(f"{self.path}: frame {i}: ground truth parts {got} differ from the first "
                                  f"frame's {want}; every frame must carry the same gt")
        for name, arr in (("disparity_px", None if gt is None else gt.disparity_px),
                          ("moving_ids", None if gt is None else gt.moving_ids)):
            if arr is not None and tuple(arr.shape) != (self.size[1], self.size[0]):
                raise ClipFormatError(f"{self.path}: frame {i}: gt.{name} has shape {arr.shape}, expected "
                                      f"({self.size[1]}, {self.size[0]})")
        return parts

    def _check_disk(self) -> None:
        if self.min_free_bytes <= 0:
            return
        free = shutil.disk_usage(self.path).free
        if free < self.min_free_bytes:
            self.close()
            raise DiskFullError(f"{self.path}: only {free / 1e6:.1f} MB free (< {self.min_free_bytes / 1e6:.1f} MB);"
                                f" stopped after {self.frames_written} frames, the clip is closed and valid."
                                " Free some space or record to another disk")

    def _open_gt(self, parts: tuple[bool, bool, bool]) -> None:
        gt = self.path / "gt"
        if parts[0]:
            (gt / "disparity").mkdir(parents=True, exist_ok=True)
        if parts[1]:
            (gt / "moving").mkdir(parents=True, exist_ok=True)
        if parts[2] and self._objects is None:
            gt.mkdir(exist_ok=True)
            self._objects = open(gt / "objects.jsonl", "a", newline="\n")
        if self.fsync:
            fsync_dir(self.path)
            if any(parts):
                fsync_dir(gt)

    def write(self, frame: StereoFrame) -> None:
        """Append ``frame`` as frame number ``frames_written`` (its own ``index`` is not used).

        The frame is committed when this returns; on an exception nothing of it stays on disk.
        """
        if self.closed:
            raise ClipFormatError(f"{self.path}: write() after close()")
        parts = self._check_frame(frame)
        self._check_disk()
        i = self.frames_written
        name = frame_name(i)
        files = [(self.path / "left" / name, encode_png(frame.left, self.png_compression)),
                 (self.path / "right" / name, encode_png(frame.right, self.png_compression))]
        gt = frame.gt
        if parts[0]:
            files.append((self.path / "gt" / "disparity" / name,
                          encode_png(encode_disparity(gt.disparity_px), self.png_compression)))
        if parts[1]:
            files.append((self.path / "gt" / "moving" / name,
                          encode_png(np.asarray(gt.moving_ids).astype(np.uint16, copy=False), self.png_compression)))
        obj_line = objects_line(i, gt.objects) + "\n" if parts[2] else None
        ts_line = f"{i},{float(frame.t_s)!r}\n"
        right_line = f"{i},{float(frame.t_s) + float(frame.right_offset_s)!r}\n"
        if not math.isfinite(float(frame.right_offset_s)):
            raise ClipFormatError(f"{self.path}: frame {i}: right_offset_s is {frame.right_offset_s!r}")

        self._in_write = True
        written: list[Path] = []
        ts_pos = self._ts.tell()
        obj_pos = right_pos = None
        try:
            if self._gt_parts is None:
                self._open_gt(parts)
            for p, data in files:
                written.append(p)
                write_atomic(p, data, self.fsync)
            if obj_line is not None:
                obj_pos = self._objects.tell()
                self._objects.write(obj_line)
                self._sync(self._objects)
            self._ts.write(ts_line)
            self._sync(self._ts)
            if self._right_ts is None and frame.right_offset_s != 0:
                self._open_right_timestamps()
            if self._right_ts is not None:
                right_pos = self._right_ts.tell()
                self._right_ts.write(right_line)
                self._sync(self._right_ts)
            self.frames_written = i + 1
            self._write_meta(recording=True)  # the commit point
        except BaseException as e:
            self.frames_written = i
            self._rollback(written, ts_pos, obj_pos, right_pos)
            self._in_write = False
            if isinstance(e, OSError) and e.errno == errno.ENOSPC:
                try:
                    self.close()
                except OSError:
                    # meta.json could not be rewritten either: it still holds the committed frames
                    # with "recording": true, which readers and the validator accept.
                    pass
                raise DiskFullError(f"{self.path}: disk full while writing frame {i}; stopped after {i} "
                                    "frames, the clip is closed and valid. Free some space or record to "
                                    "another disk") from e
            raise
        if self._gt_parts is None:
            self._gt_parts = parts
        self._last_t = float(frame.t_s)
        self._in_write = False
        if self._pending_signal is not None:
            self._stop_for_signal(self._pending_signal)

    def _open_right_timestamps(self) -> None:
        """Start right_timestamps.csv; the frames committed before were synchronised: their right
        capture times are their left ones (the rows of timestamps.csv)."""
        earlier = read_timestamps(self.path)[:self.frames_written]
        p = self.path / RIGHT_TIMESTAMPS
        f = open(p, "w", newline="\n")
        try:
            f.write(TIMESTAMPS_HEADER + "\n" + "".join(f"{a},{b}\n" for a, b in earlier))
            self._sync(f)
            if self.fsync:
                fsync_dir(self.path)
        except BaseException:  # (no half-written file: a later late frame starts it again)
            f.close()
            p.unlink(missing_ok=True)
            raise
        self._right_ts = f

    def _rollback(self, written: list[Path], ts_pos: int, obj_pos: int | None,
                  right_pos: int | None = None) -> None:
        """Remove what an interrupted write() left of its frame (best effort, never raises)."""
        for p in written:
            for q in (p, p.with_name(TMP_PREFIX + p.name)):
                try:
                    q.unlink()
                except OSError:
                    pass
        for f, pos in ((self._ts, ts_pos), (self._objects, obj_pos), (self._right_ts, right_pos)):
            if f is None or pos is None:
                continue
            try:
                f.flush()
                f.seek(pos)
                f.truncate()
            except (OSError, ValueError):
                pass
        try:
            self._write_meta(recording=True)
        except OSError:
            pass

    def close(self) -> None:
        """Finish the clip: meta.json gets ``"recording": false``. Idempotent."""
        if self.closed:
            return
        self.closed = True
        outer = self._in_write
        self._in_write = True  # a signal arriving now is handled once the clip is closed
        try:
            for f in (self._ts, self._objects, self._right_ts):
                if f is not None:
                    try:
                        self._sync(f)
                    except OSError:
                        pass
                    f.close()
            self._write_meta(recording=False)
            for folder in (self.path, self.path / "left", self.path / "right",
                           self.path / "gt", self.path / "gt" / "disparity", self.path / "gt" / "moving"):
                if folder.is_dir():
                    for q in folder.glob(TMP_PREFIX + "*"):
                        q.unlink(missing_ok=True)
        finally:
            self._in_write = outer
            self._restore_signal_handlers()
        if self._pending_signal is not None and not outer:
            signum, self._pending_signal = self._pending_signal, None
            raise KeyboardInterrupt if signum == signal.SIGINT else SystemExit(128 + int(signum))

    def __enter__(self) -> "ClipWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
