"""Check a clip folder against the clip format spec (v1) and list every problem found.

``validate_clip(path)`` never raises for a bad clip: it returns ``Problem``s, each naming the file,
the frame (or None) and what is wrong. Unknown files, folders and keys are ignored, as the spec
asks, so clips written by other programs (BGR PNGs, extra keys, no gt) validate.

A clip whose meta.json still says ``"recording": true`` was written by a ClipWriter that was killed
(SIGKILL, power loss): its committed frames are checked as usual, and the one uncommitted frame a
kill can leave after them (PNGs, a timestamps row or objects line, possibly cut short) is reported
as a *warning*, not an error: readers ignore it.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from casnav.errors import ClipFormatError
from casnav.io.clip import CLIP_FORMAT, CLIP_VERSION, META_KEYS, RECORDING_KEY, TIMESTAMPS_HEADER
from casnav.io.gt_codec import parse_objects_line
from casnav.io.png import frame_name, png_size, read_image
from casnav.rig import RECTIFIED_KEYS, REQUIRED_KEYS

FRAME_FILE = re.compile(r"^(\d{6})\.png$")
ERROR, WARNING = "error", "warning"


@dataclass(frozen=True)
class Problem:
    """One finding. file: path of the file or folder concerned; frame: index or None."""

    file: str
    frame: int | None
    message: str
    severity: str = ERROR

    def __str__(self) -> str:
        where = self.file if self.frame is None else f"{self.file}: frame {self.frame}"
        tag = "warning: " if self.severity == WARNING else ""
        return f"{tag}{where}: {self.message}"


def errors(problems: list[Problem]) -> list[Problem]:
    """Only the problems that make a clip non-conforming (not the warnings)."""
    return [p for p in problems if p.severity == ERROR]


class _Checker:
    def __init__(self, path: Path, decode: bool):
        self.path = path
        self.decode = decode
        self.problems: list[Problem] = []
        self.interrupted = False

    def add(self, rel: str | os.PathLike, frame: int | None, message: str, severity: str = ERROR) -> None:
        self.problems.append(Problem(str(self.path / rel), frame, message, severity))

    # ------------------------------------------------------------------ meta.json
    def meta(self) -> tuple[int | None, tuple[int, int] | None, bool | None]:
        """(frames, (width, height), rectified), None for what is unusable."""
        p = self.path / "meta.json"
        if not p.is_file():
            self.add("meta.json", None, "missing (every clip needs meta.json)")
            return None, None, None
        try:
            meta = json.loads(p.read_text())
        except (OSError, ValueError) as e:
            self.add("meta.json", None, f"not valid JSON ({e})")
            return None, None, None
        if not isinstance(meta, dict):
            self.add("meta.json", None, "must hold a JSON object")
            return None, None, None
        missing = [k for k in META_KEYS if k not in meta]
        if missing:
            self.add("meta.json", None, f"missing key(s) {', '.join(missing)}")
        if "source" not in meta:
            self.add("meta.json", None, 'no "source" key (free text: camera model, sim seed, dataset)', WARNING)
        self.interrupted = meta.get(RECORDING_KEY) is True
        if "format" in meta and meta["format"] != CLIP_FORMAT:
            self.add("meta.json", None, f'"format" is {meta["format"]!r}, expected {CLIP_FORMAT!r}')
        if "version" in meta and meta["version"] != CLIP_VERSION:
            self.add("meta.json", None, f'"version" is {meta["version"]!r}; this reader knows version {CLIP_VERSION}')
        if "fps" in meta and not (_is_number(meta["fps"]) and meta["fps"] > 0):
            self.add("meta.json", None, f'"fps" must be a positive number, got {meta["fps"]!r}')
        n = size = rect = None
        if "frames" in meta:
            if _is_int(meta["frames"]) and meta["frames"] >= 0:
                n = int(meta["frames"])
            else:
                self.add("meta.json", None, f'"frames" must be an integer >= 0, got {meta["frames"]!r}')
        if "width" in meta and "height" in meta:
            w, h = meta["width"], meta["height"]
            if _is_int(w) and _is_int(h) and w > 0 and h > 0:
                size = (int(w), int(h))
            else:
                self.add("meta.json", None, f'"width"/"height" must be positive integers, got {w!r}/{h!r}')
        if "rectified" in meta:
            if isinstance(meta["rectified"], bool):
                rect = meta["rectified"]
            else:
                self.add("meta.json", None, f'"rectified" must be true or false, got {meta["rectified"]!r}')
        if self.interrupted:
            self.add("meta.json", None, '"recording" is true: the writer did not close this clip '
                     "(killed?); frames after the committed ones are ignored", WARNING)
        return n, size, rect

    # ------------------------------------------------------------------ calib.yaml
    def calib(self, size: tuple[int, int] | None, rectified: bool | None) -> tuple[int, int] | None:
        p = self.path / "calib.yaml"
        if not p.is_file():
            self.add("calib.yaml", None, "missing (every clip needs its calibration)")
            return None
        try:
            fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
            ok = fs.isOpened()
        except cv2.error:
            ok = False
        if not ok:
            self.add("calib.yaml", None, "not a readable OpenCV FileStorage YAML file")
            return None
        try:
            keys = set(fs.root().keys())
            missing = [k for k in REQUIRED_KEYS if k not in keys]
            if missing:
                self.add("calib.yaml", None, f"missing key(s) {', '.join(missing)}")
            if rectified:
                missing = [k for k in RECTIFIED_KEYS if k not in keys]
                if missing:
                    self.add("calib.yaml", None, f"missing key(s) {', '.join(missing)} "
                             "(meta.json says the clip is rectified)")
            shapes = {"K1": (3, 3), "K2": (3, 3), "R": (3, 3), "R1": (3, 3), "R2": (3, 3),
                      "P1": (3, 4), "P2": (3, 4), "Q": (4, 4)}
            for k, shape in shapes.items():
                if k in keys:
                    m = fs.getNode(k).mat()
                    if m is None or m.shape != shape:
                        self.add("calib.yaml", None, f"key {k} must be a {shape[0]}x{shape[1]} matrix, "
                                 f"got {None if m is None else m.shape}")
            if "T" in keys:
                m = fs.getNode("T").mat()
                if m is None or m.size != 3:
                    self.add("calib.yaml", None, "key T must hold 3 values (metres)")
            csize = None
            if "image_width" in keys and "image_height" in keys:
                csize = (int(fs.getNode("image_width").real()), int(fs.getNode("image_height").real()))
        finally:
            fs.release()
        if csize is not None and size is not None and csize != size:
            self.add("calib.yaml", None, f"calibration is for {csize[0]}x{csize[1]} images but meta.json says "
                     f"{size[0]}x{size[1]}")
        return csize

    # ------------------------------------------------------------------ timestamps.csv
    def timestamps(self, n: int | None) -> int | None:
        p = self.path / "timestamps.csv"
        if not p.is_file():
            self.add("timestamps.csv", None, "missing")
            return None
        lines = p.read_text(errors="replace").splitlines()
        if not lines or lines[0].strip().lstrip("\ufeff").replace(" ", "") != TIMESTAMPS_HEADER:
            got = lines[0] if lines else "(empty file)"
            self.add("timestamps.csv", None, f'header must be "{TIMESTAMPS_HEADER}", got {got!r}')
            return None
        rows = [ln for ln in lines[1:] if ln.strip()]
        prev = None
        for i, line in enumerate(rows):
            tail = self.interrupted and n is not None and i >= n
            parts = [s.strip() for s in line.split(",")]
            t = _float(parts[1]) if len(parts) >= 2 else None
            if tail:
                self.add("timestamps.csv", i, "row of an uncommitted frame (interrupted recording), ignored",
                         WARNING)
                continue
            if not (len(parts) >= 2 and _is_int_str(parts[0]) and int(parts[0]) == i):
                self.add("timestamps.csv", i, f"row {i + 2} must start with frame number {i}, got {line!r}")
            if t is None or not math.isfinite(t):
                self.add("timestamps.csv", i, f"row {i + 2}: t_s must be a finite number, got {line!r}")
                continue
            if prev is not None and t <= prev:
                self.add("timestamps.csv", i, f"non-monotonic timestamp: t_s {t!r} is not after frame {i - 1}'s "
                         f"{prev!r}")
            prev = t
        k = len(rows)
        if n is not None and k < n:
            self.add("timestamps.csv", None, f"{k} rows but meta.json says {n} frames "
                     f"(frames {k}..{n - 1} have no timestamp)")
        elif n is not None and k > n and not (self.interrupted and k == n + 1):
            self.add("timestamps.csv", None, f"{k} rows but meta.json says {n} frames")
        return k

    def right_timestamps(self, n: int | None) -> None:
        """right_timestamps.csv, a file of ours (an unsynchronised pair's right capture times):
        optional; when present, the header of timestamps.csv and a finite time for every frame."""
        name = "right_timestamps.csv"
        p = self.path / name
        if not p.is_file():
            return
        lines = p.read_text(errors="replace").splitlines()
        if not lines or lines[0].strip().lstrip("\ufeff").replace(" ", "") != TIMESTAMPS_HEADER:
            got = lines[0] if lines else "(empty file)"
            self.add(name, None, f'header must be "{TIMESTAMPS_HEADER}", got {got!r}')
            return
        rows = [ln for ln in lines[1:] if ln.strip()]
        for i, line in enumerate(rows[:n]):
            parts = [s.strip() for s in line.split(",")]
            t = _float(parts[1]) if len(parts) >= 2 else None
            if not (len(parts) >= 2 and _is_int_str(parts[0]) and int(parts[0]) == i) or t is None \
                    or not math.isfinite(t):
                self.add(name, i, f"row {i + 2} must be frame number {i} and a finite t_s, got {line!r}")
        if n is not None and len(rows) < n:
            self.add(name, None, f"{len(rows)} rows but meta.json says {n} frames (delete the file to "
                     "read the pair as synchronised)")

    # ------------------------------------------------------------------ frame files
    def frame_files(self, folder: str, n: int) -> set[int]:
        """Indices present in ``folder``; missing and extra frames reported."""
        d = self.path / folder
        if not d.is_dir():
            self.add(folder, None, f"folder missing (expected {n} frames)")
            return set()
        present = set()
        for name in os.listdir(d):
            m = FRAME_FILE.match(name)
            if m:
                present.add(int(m.group(1)))
        for i in range(n):
            if i not in present:
                self.add(Path(folder) / frame_name(i), i, "missing frame")
        for i in sorted(j for j in present if j >= n):
            if self.interrupted and i == n:
                self.add(Path(folder) / frame_name(i), i, "uncommitted frame of an interrupted recording, ignored",
                         WARNING)
            else:
                self.add(Path(folder) / frame_name(i), i, f"extra frame: meta.json says {n} frames (0..{n - 1})")
        return present

    def load(self, rel: Path, i: int) -> np.ndarray | tuple[int, int] | None:
        """The decoded image, or its (w, h) from the header when not decoding; None if unreadable."""
        try:
            if self.decode:
                return read_image(self.path / rel, i)
            wh = png_size(self.path / rel)
            if wh is None:
                self.add(rel, i, "not a PNG file (bad header)")
            return wh
        except ClipFormatError:
            self.add(rel, i, "unreadable PNG (truncated or corrupt)")
        except OSError as e:
            self.add(rel, i, f"cannot read ({e.strerror})")
        return None

    def images(self, n: int, size: tuple[int, int] | None, csize: tuple[int, int] | None) -> None:
        left = self.frame_files("left", n)
        right = self.frame_files("right", n)
        gt_parts = [f for f in ("gt/disparity", "gt/moving") if (self.path / f).is_dir()]
        gt_present = {f: self.frame_files(f, n) for f in gt_parts}
        calib_checked = False
        for i in range(n):
            name = frame_name(i)
            li = self.load(Path("left") / name, i) if i in left else None
            ri = self.load(Path("right") / name, i) if i in right else None
            lsize = _size_of(li)
            rsize = _size_of(ri)
            for side, img, s in (("left", li, lsize), ("right", ri, rsize)):
                if isinstance(img, np.ndarray) and img.dtype != np.uint8:
                    self.add(Path(side) / name, i, f"{img.dtype} image; frames must be 8-bit gray or BGR")
                if s is not None and size is not None and s != size:
                    self.add(Path(side) / name, i, f"image is {s[0]}x{s[1]} but meta.json says {size[0]}x{size[1]}")
            if lsize is not None and rsize is not None and lsize != rsize:
                self.add(Path("right") / name, i, f"left/right size mismatch: right is {rsize[0]}x{rsize[1]}, "
                         f"left is {lsize[0]}x{lsize[1]}")
            elif isinstance(li, np.ndarray) and isinstance(ri, np.ndarray) and li.ndim != ri.ndim:
                self.add(Path("right") / name, i, "left and right differ in channels (one gray, one colour)")
            if not calib_checked and lsize is not None and csize is not None:
                calib_checked = True
                if lsize != csize and (size is None or size == csize):
                    self.add("calib.yaml", None, f"calibration is for {csize[0]}x{csize[1]} images but the "
                             f"images are {lsize[0]}x{lsize[1]} (left/{name})")
            ref = lsize or size
            for folder in gt_parts:
                if i not in gt_present[folder]:
                    continue
                g = self.load(Path(folder) / name, i)
                if isinstance(g, np.ndarray) and (g.dtype != np.uint16 or g.ndim != 2):
                    self.add(Path(folder) / name, i, f"must be a single-channel uint16 PNG, got {g.dtype} "
                             f"with shape {g.shape}")
                gs = _size_of(g)
                if gs is not None and ref is not None and gs != ref:
                    self.add(Path(folder) / name, i, f"is {gs[0]}x{gs[1]} but the left image is {ref[0]}x{ref[1]}")

    # ------------------------------------------------------------------ objects.jsonl
    def objects(self, n: int) -> None:
        p = self.path / "gt" / "objects.jsonl"
        if not p.is_file():
            return
        rel = Path("gt") / "objects.jsonl"
        lines = [ln for ln in p.read_text(errors="replace").splitlines() if ln.strip()]
        for i, line in enumerate(lines):
            if self.interrupted and i >= n:
                self.add(rel, i, "line of an uncommitted frame (interrupted recording), ignored", WARNING)
                continue
            try:
                frame, _ = parse_objects_line(line)
            except (ValueError, KeyError, TypeError) as e:
                self.add(rel, i, f"line {i + 1}: {e}")
                continue
            if frame != i:
                self.add(rel, i, f'line {i + 1} has "frame": {frame}, expected {i}')
        k = len(lines)
        if k < n:
            self.add(rel, None, f"{k} lines but meta.json says {n} frames (frames {k}..{n - 1} have none)")
        elif k > n and not (self.interrupted and k == n + 1):
            self.add(rel, None, f"{k} lines but meta.json says {n} frames")


def validate_clip(path: str | os.PathLike, decode: bool = True) -> list[Problem]:
    """All problems of the clip folder ``path`` (errors and warnings; ``errors()`` filters).

    decode: decode every PNG (finds truncated files); False only reads PNG headers (fast).
    """
    path = Path(path)
    if not path.is_dir():
        return [Problem(str(path), None, "not a folder (a clip is a folder with meta.json, calib.yaml, "
                        "timestamps.csv, left/, right/)")]
    if not (path / "meta.json").exists():
        from casnav.io.kitti import is_kitti_raw_drive, is_kitti_scene_flow

        if is_kitti_raw_drive(path) or is_kitti_scene_flow(path):
            return [Problem(str(path), None, "a KITTI folder, not a casnav clip: casnav reads it as is "
                            "(open_clip, `casnav clip info`); `casnav clip convert` makes a casnav clip of it")]
    c = _Checker(path, decode)
    n, size, rect = c.meta()
    csize = c.calib(size, rect)
    k = c.timestamps(n)
    c.right_timestamps(n)
    if n is None:  # meta unusable: check the frames the timestamps (or left/) list
        n = k if k is not None else len([f for f in os.listdir(path / "left") if FRAME_FILE.match(f)]) \
            if (path / "left").is_dir() else 0
    c.images(n, size, csize)
    c.objects(n)
    return c.problems


# ---------------------------------------------------------------------------- helpers
def _size_of(img) -> tuple[int, int] | None:
    if img is None:
        return None
    if isinstance(img, tuple):
        return img
    return int(img.shape[1]), int(img.shape[0])


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_int_str(s: str) -> bool:
    return s.isdigit()


def _float(s: str) -> float | None:
    try:
        return float(s)
    except ValueError:
        return None
