"""Pyramidal Lucas–Kanade tracking on pyramids built once per frame.

OpenCV's ``calcOpticalFlowPyrLK`` builds the pyramids of both images and the derivatives of the
first on every call: the tracker's forward pass (previous → current) and its forward–backward
check (current → previous) built four pyramids and two sets of derivatives a frame, and
OpenCV's Python binding cannot take pyramids built before (opencv/opencv#4777). Here a frame's
``Pyramid`` (its levels and their Scharr derivatives) is built once and serves as J of the
forward pass, as I of the backward check and as I of the next frame's forward pass; the points
are tracked by ``_lk_kernels.track_points``, OpenCV's algorithm in float32 on lane vectors.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from casnav._simd import LANES
from casnav.motion import _lk_kernels as LK

MIN_EIG_THRESHOLD = 1e-4  # OpenCV's default minEigThreshold (smaller eigenvalue of G / win², its units)


@dataclass(frozen=True)
class Pyramid:
    """A frame's image pyramid for ``track``, in the padded flat layout of ``_lk_kernels``.

    image, dx, dy: flat float32 arrays (gray levels; Scharr derivatives, 32 × gray levels / px);
    geom: (levels + 1, 4) int64 (offset, row stride, height, width) per level; win: the LK window
    side the padding was made for, px; size: (width, height) of level 0, px.
    """

    image: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    geom: np.ndarray
    win: int
    size: tuple[int, int]

    @property
    def levels(self) -> int:
        """Levels above the base image."""
        return len(self.geom) - 1


def pyramid_levels(width: int, height: int, win: int, max_levels: int) -> int:
    """Levels above the base image OpenCV's ``buildOpticalFlowPyramid`` makes for an image of this
    size: at most ``max_levels``, and no level whose halved size would be ``win`` px or less."""
    levels, w, h = 0, width, height
    while levels < max_levels:
        w, h = (w + 1) // 2, (h + 1) // 2
        if w <= win or h <= win:
            break
        levels += 1
    return levels


def build_pyramid(gray: np.ndarray, win: int, max_levels: int, reuse: Pyramid | None = None) -> Pyramid:
    """The pyramid of an (H, W) uint8 image for windows of ``win`` px: ``pyramid_levels`` levels
    above it by ``cv2.pyrDown`` (as OpenCV's own), each with its Scharr derivatives. ``reuse``: a
    pyramid no longer needed whose arrays are overwritten when they fit (a frame's pyramid is
    ~1.4 MB at 320x240; allocated anew, its pages are faulted in on every frame)."""
    if gray.ndim != 2 or gray.dtype != np.uint8:
        raise ValueError(f"build_pyramid needs an (H, W) uint8 image, got {gray.shape} {gray.dtype}")
    h, w = gray.shape
    levels = pyramid_levels(w, h, win, max_levels)
    right = win + LANES * (-(-win // LANES))
    sizes, geom, offset = [(h, w)], [], 0
    for _ in range(levels):
        sizes.append(((sizes[-1][0] + 1) // 2, (sizes[-1][1] + 1) // 2))
    for lh, lw in sizes:
        geom.append((offset, lw + win + right, lh, lw))
        offset += (lh + 2 * win) * (lw + win + right)
    if reuse is not None and reuse.image.size == offset:
        img, dx, dy = reuse.image, reuse.dx, reuse.dy
    else:
        img, dx, dy = (np.empty(offset, np.float32) for _ in range(3))
    level = gray
    for k, (off, stride, lh, lw) in enumerate(geom):
        if k:
            level = cv2.pyrDown(level)
        rows = lh + 2 * win
        view = img[off:off + rows * stride].reshape(rows, stride)
        view[:] = cv2.copyMakeBorder(level, win, win, win, right, cv2.BORDER_REFLECT_101)
    geom = np.array(geom, np.int64)
    LK.scharr_derivatives(img, geom, win, dx, dy)  # = cv2.Scharr of each level, CV_32F (tested)
    return Pyramid(img, dx, dy, geom, int(win), (int(w), int(h)))


def _check_pair(first: Pyramid, second: Pyramid) -> None:
    if first.size != second.size or first.win != second.win or first.levels != second.levels:
        raise ValueError(f"LK pyramids differ: {first.size} / {second.size} px, windows {first.win} / {second.win}, "
                         f"levels {first.levels} / {second.levels}")


def _points(points_px: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(points_px, np.float32).reshape(-1, 2))


def track(first: Pyramid, second: Pyramid, points_px: np.ndarray, max_iterations: int,
          epsilon_px: float, guess_px: np.ndarray | None = None,
          levels: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 2) px of ``first``'s image tracked into ``second``'s: (N, 2) float32 px and
    (N,) bool status (False = lost), as ``cv2.calcOpticalFlowPyrLK(..., winSize=(win, win),
    maxLevel=levels, criteria=(COUNT | EPS, max_iterations, epsilon_px))`` would give them.
    ``guess_px``: (N, 2) px in ``second`` where each search starts (OpenCV's
    OPTFLOW_USE_INITIAL_FLOW), None = at the points themselves; ``levels``: the pyramid levels
    above the base image to use (OpenCV's maxLevel), None = all the pyramids have."""
    _check_pair(first, second)
    pts = _points(points_px)
    guess = pts if guess_px is None else _points(guess_px)
    if guess.shape != pts.shape:
        raise ValueError(f"LK guesses {guess.shape} do not match the points {pts.shape}")
    top = first.levels if levels is None else int(levels)
    if not 0 <= top <= first.levels:
        raise ValueError(f"LK levels must be in [0, {first.levels}] (the pyramids' levels), got {levels}")
    out = np.empty_like(pts)
    status = np.empty(len(pts), np.uint8)
    patch = np.empty((3, first.win * LANES * (-(-first.win // LANES))), np.float32)
    LK.track_points(first.image, first.dx, first.dy, first.geom, second.image, second.geom, pts, guess, first.win,
                    top, int(max_iterations), float(epsilon_px) ** 2, MIN_EIG_THRESHOLD, patch, out, status)
    return out, status.astype(bool)


def window_difference(first: Pyramid, second: Pyramid, points_px: np.ndarray,
                      second_px: np.ndarray) -> np.ndarray:
    """(N,) float32 mean absolute difference, gray levels, of the LK window (``win`` × ``win``,
    bilinearly interpolated) of ``first``'s base image at each of ``points_px`` (N, 2) px and of
    ``second``'s at the matching row of ``second_px``: how well a track's match fits. NaN where
    a window leaves the padded image."""
    _check_pair(first, second)
    a, b = _points(points_px), _points(second_px)
    if a.shape != b.shape:
        raise ValueError(f"window_difference: {a.shape} points against {b.shape}")
    out = np.empty(len(a), np.float32)
    LK.window_differences(first.image, first.geom, second.image, second.geom, a, b, first.win, out)
    return out
