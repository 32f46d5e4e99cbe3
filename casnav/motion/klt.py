"""Sparse KLT trajectories over a sliding window of frames.

Shi–Tomasi corners are tracked frame to frame by pyramidal Lucas–Kanade (OpenCV's algorithm
on pyramids built once per frame: ``casnav.motion.lucas_kanade``); a track
survives only if tracking back from the new frame lands within ``fb_max_error_px`` of where it
started (forward–backward check; ``fb_moving_max_error_px`` for the tracks the motion stage
flags moving, ``set_moving``). New corners are detected where the image has no tracks
(a mask around existing points) and, more densely, around focus points the motion stage names
(``set_focus``: the points it currently believes move). Each track keeps its positions over the last ``window_frames``
frames and, once the depth map of a frame is known, the disparity sampled at those positions.
A track whose LK answer has a second, equally good match where the frame's background homography
puts it (periodic texture: the window locked onto the next brick course) is dropped
(``MotionParams.ambiguity_check``).

A change of exposure between two frames (a camera's auto-exposure) is measured at the tracks
(``exposure_gain``) and, when it is large enough, the new frame is scaled back before LK runs
again on it (``MotionParams.exposure_*``): LK matches raw intensities, and a brighter frame pulls
every track towards where the intensities agree, a coherent false motion.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from casnav._stat_kernels import median
from casnav.errors import CasnavError
from casnav.motion import _klt_kernels as KK
from casnav.motion import lucas_kanade
from casnav.motion.homography import fit_homography_trimmed, transfer_error
from casnav.motion.params import MotionParams

CORNER_GRADIENT_PX = 3  # Sobel aperture of the Shi–Tomasi score (goodFeaturesToTrack's own)
NOISE_TILE_PX = 16  # tiles of the flat-area noise estimate (flat_noise_sigma), px
NOISE_TILE_QUANTILE = 0.1  # ... the quantile of the tiles' responses it takes: the flattest tenth
NOISE_QUANTILE_BIAS = 0.90  # ... that quantile over the mean response of pure Gaussian noise (0.889-0.906
                            # over 160x120 to 640x400 images at 2, 4 and 8 DN)


def flat_noise_sigma(gray: np.ndarray) -> float:
    """Sensor noise 1-sigma, DN, of a (H, W) uint8 image (at least 18 px each way), from its
    flattest parts: Immerkær's Laplacian-difference response (which cancels smooth structure)
    averaged over 16 px tiles, the tenth of the tiles with the least response, unbiased for pure
    noise. Texture raises the whole image's mean response (Immerkær's own estimate reads 5.6 DN
    on KITTI brought down to 320 px, 6.9 on Middlebury Aloe), but a street leaves some tiles flat
    (sky, road, wall): 1.3-1.7 and 2.6 there; on the sim at 2 / 4 / 8 DN it reads 2.1 / 4.1 / 8.1,
    and 0.2 without noise."""
    tiles = KK.laplacian_block_mean_abs(np.ascontiguousarray(gray, np.uint8), NOISE_TILE_PX)
    if tiles.size == 0:
        raise CasnavError(f"flat_noise_sigma: a {gray.shape[1]}x{gray.shape[0]} image has no "
                          f"{NOISE_TILE_PX} px tile")
    q = float(KK.quantile_linear(tiles.reshape(-1), NOISE_TILE_QUANTILE))  # = np.quantile (tested)
    return float(np.sqrt(np.pi / 2.0) / 6.0 * q / NOISE_QUANTILE_BIAS)


def _points_f64(points_px: np.ndarray) -> np.ndarray:
    """(N, 2) C-contiguous float64 copy (or the array itself) of points px."""
    return np.ascontiguousarray(np.asarray(points_px, np.float64).reshape(-1, 2))


def patch_means(integral: np.ndarray, points_px: np.ndarray, side_px: int) -> np.ndarray:
    """(N,) float64 mean of the image over the side_px-wide square around each point (N, 2) px,
    cut to the image; ``integral``: the image's (H+1, W+1) ``cv2.integral``."""
    return KK.patch_means(integral, _points_f64(points_px), int(side_px))


def exposure_gain(prev_integral: np.ndarray, integral: np.ndarray, prev_px: np.ndarray, px: np.ndarray,
                  params: MotionParams) -> float | None:
    """The factor that takes this frame's brightness back to the previous one's: the median over
    the tracks of the ratio of their patch means (``patch_means``, ``exposure_patch_px`` wide),
    previous frame at prev_px (N, 2) against this one at px (N, 2), over the patches not too dark
    or bright in either; None with fewer than ``exposure_min_points`` of them."""
    p = params
    ratios = KK.usable_patch_ratios(prev_integral, integral, _points_f64(prev_px), _points_f64(px),
                                    int(p.exposure_patch_px), float(p.exposure_dark_dn), float(p.exposure_bright_dn))
    if len(ratios) < p.exposure_min_points:
        return None
    return float(median(ratios))


def _shifted(a: np.ndarray, axis: int, last) -> np.ndarray:
    """A new array: ``a`` moved one step back along ``axis`` (0 or 1), the last slot = ``last``
    (what np.roll(a, -1, axis) and an assignment do, without np.roll's generic indexing)."""
    out = np.empty_like(a)
    if axis == 0:
        out[:-1] = a[1:]
        out[-1] = last
    else:
        out[:, :-1] = a[:, 1:]
        out[:, -1] = last
    return out


# the per-track arrays of a TrackWindow, (N, W, ...): name, dtype, shape per frame, and what a
# column starts as (a new frame's, a new track's, a forgotten one's); every method that adds,
# drops or shifts tracks goes through this list
_TRACK_ARRAYS = (("xy", np.float32, (2,), np.nan), ("disparity_px", np.float32, (), np.nan),
                 ("sigma_disparity_px", np.float32, (), np.nan), ("on_edge", np.bool_, (), False),
                 ("cov_px2", np.float64, (3,), np.nan), ("edge_normal", np.float32, (2,), np.nan),
                 ("near_disparity_px", np.float32, (), np.nan), ("far_disparity_px", np.float32, (), np.nan))


class TrackWindow:
    """Trajectories of the live tracks over the last W frames (column W-1 = current frame).

    ids: (N,) int64 track ids. xy: (N, W, 2) float32 positions, px, NaN before a track started.
    disparity_px: (N, W) float32 disparity at those positions, NaN = unknown.
    sigma_disparity_px: (N, W) float32 its 1-sigma, px.
    cov_px2: (N, W, 3) float64 (cxx, cxy, cyy) KLT localisation covariance in each frame, px²,
        from the structure tensor of the point's window (large along an edge: aperture problem).
    on_edge: (N, W) bool, the point was at a depth edge in that frame (its KLT window may mix two
        surfaces: an occlusion T-junction is no world point).
    edge_normal: (N, W, 2) float32 unit normal of the occluding contour at an edge point (far
        side → near side), NaN = not an edge point or unknown.
    near_disparity_px: (N, W) float32 disparity of the near side at an edge point, NaN = none.
    far_disparity_px: (N, W) float32 disparity of the far side at an edge point whose near side is
        thinner than the LK window plus the matcher's fattening (``_klt_kernels.edge_normals``,
        ``MotionParams.thin_edge_interval_steps``), NaN = none or not thin.
    t_s: (W,) float64 frame times, NaN = none.
    frame_index: (W,) int64 frame counter of each column, -1 = none.
    pose: (W, 4, 4) float64 camera-from-reference transform of each frame (X_cam = pose X_ref),
        set by the ego-motion estimate, NaN = unknown.
    hom: (W, 3, 3) float64 homography from a reference image to each frame (homography model),
        NaN = unknown.
    """

    def __init__(self, window: int):
        self.W = int(window)
        self.ids = np.zeros(0, np.int64)
        for name, dtype, shape, fill in _TRACK_ARRAYS:
            setattr(self, name, np.full((0, self.W) + shape, fill, dtype))
        self.t_s = np.full(self.W, np.nan)
        self.frame_index = np.full(self.W, -1, np.int64)
        self.pose = np.full((self.W, 4, 4), np.nan)
        self.hom = np.full((self.W, 3, 3), np.nan)

    def __len__(self) -> int:
        return int(self.ids.size)

    @property
    def current_px(self) -> np.ndarray:
        """(N, 2) float32 current positions, px."""
        return self.xy[:, -1]

    def keep(self, mask: np.ndarray) -> None:
        self.ids = self.ids[mask]
        for name, *_ in _TRACK_ARRAYS:
            setattr(self, name, getattr(self, name)[mask])

    def forget_history(self, mask: np.ndarray) -> None:
        """Treat the tracks where mask (N,) is True as born in the current frame: their earlier
        columns become unknown (e.g. a slipped track: its past was another point's)."""
        m = np.asarray(mask, bool)
        for name, _, _, fill in _TRACK_ARRAYS:
            getattr(self, name)[m, :-1] = fill

    def advance(self, new_xy: np.ndarray, t_s: float, frame_index: int) -> None:
        """Shift the window by one frame; new_xy (N, 2) are the surviving tracks' new positions."""
        for name, _, _, fill in _TRACK_ARRAYS:
            setattr(self, name, _shifted(getattr(self, name), 1, fill))
        self.xy[:, -1] = new_xy
        self._advance_frames(t_s, frame_index)

    def _advance_frames(self, t_s: float, frame_index: int) -> None:
        """Shift the per-frame arrays by one frame (the new one at time t_s, counter frame_index)."""
        self.t_s = _shifted(self.t_s, 0, t_s)
        self.frame_index = _shifted(self.frame_index, 0, frame_index)
        self.pose = _shifted(self.pose, 0, np.nan)
        self.hom = _shifted(self.hom, 0, np.nan)

    def keep_and_advance(self, mask: np.ndarray, new_xy: np.ndarray, t_s: float, frame_index: int) -> None:
        """``keep(mask)`` then ``advance(new_xy, t_s, frame_index)`` (new_xy (K, 2): the kept
        tracks' new positions), each track array gathered and shifted in one pass."""
        rows = np.flatnonzero(mask)
        self.ids = self.ids[rows]
        for name, dtype, _, fill in _TRACK_ARRAYS:
            a = getattr(self, name)
            per_frame = math.prod(a.shape[2:])  # values per track and frame
            shifted = KK.kept_shifted(a.reshape(len(a), self.W * per_frame), rows, per_frame, dtype(fill))
            setattr(self, name, shifted.reshape((len(rows),) + a.shape[1:]))
        self.xy[:, -1] = new_xy
        self._advance_frames(t_s, frame_index)

    def add(self, ids: np.ndarray, xy: np.ndarray) -> None:
        """Start tracks at the current frame."""
        n = ids.size
        self.ids = np.concatenate([self.ids, ids.astype(np.int64)])
        for name, dtype, shape, fill in _TRACK_ARRAYS:
            setattr(self, name, np.concatenate([getattr(self, name), np.full((n, self.W) + shape, fill, dtype)]))
        if n:
            self.xy[-n:, -1] = xy

    def span_frames(self) -> np.ndarray:
        """(N,) int number of window frames each track has been seen in (1 = born now)."""
        return np.isfinite(self.xy[:, :, 0]).sum(axis=1)


def _is_member(values: np.ndarray, sorted_ids: np.ndarray) -> np.ndarray:
    """(N,) bool: which of values (N,) int64 occur in sorted_ids (M,) int64, ascending: np.isin by
    binary search (np.isin's generic machinery cost ~40 us a frame)."""
    if len(sorted_ids) == 0:
        return np.zeros(len(values), bool)
    at = np.minimum(np.searchsorted(sorted_ids, values), len(sorted_ids) - 1)
    return sorted_ids[at] == values


MIN_HOMOGRAPHY_POINTS = 8  # fewer forward tracks: no background prediction for the ambiguity check
AMBIGUITY_FIT_ROUNDS = 3  # least-squares rounds of that prediction (homography.fit_homography_trimmed)


class KLTTracker:
    """Frame-to-frame KLT with forward–backward check and replenishment, over a TrackWindow."""

    def __init__(self, params: MotionParams = MotionParams()):
        self.p = params
        self.reset()

    def reset(self) -> None:
        self.window = TrackWindow(self.p.window_frames)
        self._prev: np.ndarray | None = None
        self._prev_pyramid: lucas_kanade.Pyramid | None = None  # LK pyramid of the previous image
        self._spare_pyramid: lucas_kanade.Pyramid | None = None  # one no longer needed (its buffers are reused)
        self.prev_gray: np.ndarray | None = None  # the image before the current one (for second opinions)
        self._next_id = 1
        self._frames = 0
        self._since_detect = 0
        self._after_detect = 0  # tracks right after the last detection (what the image supports)
        self._focus = np.zeros((0, 2), np.float32)
        self._moving_ids = np.zeros(0, np.int64)  # tracks checked with fb_moving_max_error_px (set_moving), sorted
        self.relaxed_ids = np.zeros(0, np.int64)  # tracks of the last frame kept only by that limit
        self._score: np.ndarray | None = None  # (H, W) float32 Shi–Tomasi score buffer
        self._prev_integral: np.ndarray | None = None  # cv2.integral of the previous image (exposure_gain)
        self.noise_sigma_dn: float | None = None  # sensor noise of the last frame, DN (sigma_track_px)
        self.exposure_gain: float | None = None  # the last frame's measured gain (previous / this), None = unknown

    def _pyramid(self, gray: np.ndarray) -> lucas_kanade.Pyramid:
        """The LK pyramid of an image, in the spare pyramid's buffers when there is one."""
        spare, self._spare_pyramid = self._spare_pyramid, None
        return lucas_kanade.build_pyramid(gray, self.p.lk_window_px, self.p.lk_levels, reuse=spare)

    def _lk(self, a: lucas_kanade.Pyramid, b: lucas_kanade.Pyramid, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out, ok = lucas_kanade.track(a, b, pts, self.p.lk_max_iterations, self.p.lk_epsilon_px)
        return out.reshape(-1, 1, 2), ok

    def track(self, gray: np.ndarray, t_s: float) -> None:
        """Advance the window to a new frame. gray: (H, W) uint8 left image."""
        if gray.ndim != 2 or gray.dtype != np.uint8:
            raise CasnavError(f"motion tracker needs an (H, W) uint8 grayscale image, got "
                              f"{gray.shape} {gray.dtype}; convert with cv2.cvtColor(..., COLOR_BGR2GRAY)")
        if self._prev is not None and gray.shape != self._prev.shape:
            raise CasnavError(f"frame at t={t_s:.3f}s is {gray.shape[1]}x{gray.shape[0]} but the previous "
                              f"was {self._prev.shape[1]}x{self._prev.shape[0]}; call reset() between streams")
        win = self.window
        h, w = gray.shape
        p = self.p
        self.relaxed_ids = np.zeros(0, np.int64)
        integral = cv2.integral(gray) if p.exposure_compensation else None
        self.exposure_gain = None
        pyramid = self._pyramid(gray)
        if self._prev is not None and len(win):
            p0 = np.ascontiguousarray(win.current_px.reshape(-1, 1, 2))
            p1, ok = self._lk(self._prev_pyramid, pyramid, p0)
            lk_pyramid = pyramid  # what LK compares with the previous image: this one, its exposure matched
            if integral is not None and self._prev_integral is not None:
                g = exposure_gain(self._prev_integral, integral, p0.reshape(-1, 2)[ok], p1.reshape(-1, 2)[ok], p)
                self.exposure_gain = g
                if g is not None and abs(g - 1.0) > p.exposure_min_change:
                    lk_gray = np.clip(np.rint(gray * np.float32(g)), 0, 255).astype(np.uint8)
                    lk_pyramid = lucas_kanade.build_pyramid(lk_gray, p.lk_window_px, p.lk_levels)
                    p1, ok = self._lk(self._prev_pyramid, lk_pyramid, p0)
            if p.ambiguity_check:
                ok &= ~self._ambiguous(lk_pyramid, p0.reshape(-1, 2), p1.reshape(-1, 2), ok)
            q = p1.reshape(-1, 2)
            b = p.border_px
            ok &= (q[:, 0] >= b) & (q[:, 1] >= b) & (q[:, 0] < w - 1 - b) & (q[:, 1] < h - 1 - b)
            relaxed = np.zeros(len(win), bool)
            if ok.any():  # forward-backward check of the tracks still alive (LK tracks each point alone)
                p0r, st2 = self._lk(lk_pyramid, self._prev_pyramid, np.ascontiguousarray(p1[ok]))
                fb = np.linalg.norm((p0r - p0[ok]).reshape(-1, 2), axis=1)
                limit = np.where(_is_member(win.ids[ok], self._moving_ids), p.fb_moving_max_error_px, p.fb_max_error_px)
                relaxed[ok] = st2 & (fb >= p.fb_max_error_px) & (fb < limit)
                ok[ok] = st2 & (fb < limit)
            self.relaxed_ids = win.ids[relaxed]
            win.keep_and_advance(ok, q[ok], t_s, self._frames)
        else:
            win.keep(np.zeros(len(win), bool))
            win.advance(np.zeros((0, 2), np.float32), t_s, self._frames)
        self._since_detect += 1
        if (len(win) == 0 or len(win) < p.replenish_below * self._after_detect
                or self._since_detect >= p.replenish_every_frames) and len(win) < p.max_tracks:
            self._replenish(gray)
            self._after_detect = len(win)
        if self._prev is not None:
            self._replenish_focus(gray)
        if len(win):
            g = KK.structure_tensors(gray, np.ascontiguousarray(win.current_px, np.float64), p.lk_window_px // 2)
            win.cov_px2[:, -1] = KK.localisation_covariance(g, self.sigma_track_px(gray), p.max_anisotropy)
        self.prev_gray = self._prev
        self._prev = gray.copy()
        self._spare_pyramid, self._prev_pyramid = self._prev_pyramid, pyramid
        self._prev_integral = integral
        self._frames += 1

    def _ambiguous(self, pyramid: lucas_kanade.Pyramid, p0: np.ndarray, p1: np.ndarray,
                   ok: np.ndarray) -> np.ndarray:
        """(N,) bool: tracks with a second, equally good match where the background puts them
        (periodic texture; ``MotionParams.ambiguity_check``). p0, p1: (N, 2) px in the previous
        image and in this one (``pyramid``); ok: (N,) bool, the tracks LK kept."""
        p = self.p
        out = np.zeros(len(p0), bool)
        if ok.sum() < MIN_HOMOGRAPHY_POINTS:
            return out
        fit = np.flatnonzero(ok)
        fit = fit[::max(1, -(-len(fit) // p.ambiguity_fit_points))]
        H = fit_homography_trimmed(p0[fit], p1[fit], p.ambiguity_inlier_px, AMBIGUITY_FIT_ROUNDS)
        if H is None:
            return out
        idx = np.flatnonzero(ok & (transfer_error(H, p0, p1) > p.ambiguity_min_px))
        if not len(idx):
            return out
        h = np.column_stack((p0[idx], np.ones(len(idx)))) @ H.T
        pred = h[:, :2] / h[:, 2:]
        q, st = lucas_kanade.track(self._prev_pyramid, pyramid, p0[idx], p.lk_max_iterations, p.lk_epsilon_px,
                                   guess_px=pred, levels=0)
        two = st & (np.linalg.norm(q - p1[idx], axis=1) > p.ambiguity_min_px)
        idx, q = idx[two], q[two]
        if not len(idx):
            return out
        first = lucas_kanade.window_difference(self._prev_pyramid, pyramid, p0[idx], p1[idx])
        second = lucas_kanade.window_difference(self._prev_pyramid, pyramid, p0[idx], q)
        out[idx[second <= p.ambiguity_difference_ratio * first]] = True
        return out

    def sigma_track_px(self, gray: np.ndarray) -> float:
        """This frame's tracker noise, px: ``sigma_track_px``, times the image's noise
        (``flat_noise_sigma``, kept in ``noise_sigma_dn``) over ``sigma_track_ref_noise_dn``
        when the image is noisier than that."""
        p = self.p
        if p.sigma_track_ref_noise_dn <= 0:
            return p.sigma_track_px
        self.noise_sigma_dn = flat_noise_sigma(gray)
        return p.sigma_track_px * max(1.0, self.noise_sigma_dn / p.sigma_track_ref_noise_dn)

    def set_moving(self, track_ids: np.ndarray) -> None:
        """Ids (M,) of the tracks whose next forward–backward check allows
        ``fb_moving_max_error_px`` instead of ``fb_max_error_px`` (those the motion stage flags
        moving); the tracks that pass only by it are ``relaxed_ids`` after the next ``track``."""
        self._moving_ids = np.sort(np.asarray(track_ids, np.int64).reshape(-1))  # (sorted for _is_member)

    def set_focus(self, points_px: np.ndarray) -> None:
        """Points (M, 2) px around which the next frames get denser corners (e.g. the points the
        motion stage currently believes move): a mover's few corners otherwise decide alone
        whether it is found. Empty = no focus."""
        self._focus = np.asarray(points_px, np.float32).reshape(-1, 2).copy()

    def _free_mask(self, shape: tuple[int, int], radius_px: float) -> np.ndarray:
        """(H, W) uint8 255 where no live track lies within radius_px and away from the border."""
        win = self.window
        h, w = shape
        if len(win):
            xi = np.clip(np.rint(win.current_px[:, 0]).astype(np.int64), 0, w - 1)
            yi = np.clip(np.rint(win.current_px[:, 1]).astype(np.int64), 0, h - 1)
        else:
            xi = yi = np.zeros(0, np.int64)
        r = max(1, int(round(radius_px)))
        disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        return KK.free_mask(h, w, xi, yi, disk, int(np.ceil(self.p.border_px)) + 1)

    def _detect(self, gray: np.ndarray, mask: np.ndarray, want: int, min_distance_px: float) -> None:
        """Start up to ``want`` Shi–Tomasi corners inside mask, spaced by min_distance_px."""
        p = self.p
        if want <= 0:
            return
        if self._score is None or self._score.shape != gray.shape:
            self._score = np.empty(gray.shape, np.float32)
        # = cv2.goodFeaturesToTrack (same corners, same order: tested), with the score map in a
        # buffer kept across frames: OpenCV allocates it anew per call, which costs more than the
        # selection itself once large allocations go through mmap
        cv2.cornerMinEigenVal(gray, p.corner_block_px, dst=self._score, ksize=CORNER_GRADIENT_PX)
        pts = KK.select_corners(self._score, np.ascontiguousarray(mask, np.uint8), int(want),
                                float(p.corner_quality), float(min_distance_px))
        if len(pts) == 0:
            return
        ids = np.arange(self._next_id, self._next_id + len(pts), dtype=np.int64)
        self._next_id += len(pts)
        self.window.add(ids, pts)

    def _replenish(self, gray: np.ndarray) -> None:
        p = self.p
        self._detect(gray, self._free_mask(gray.shape, p.corner_min_distance_px), p.max_tracks - len(self.window),
                     p.corner_min_distance_px)
        self._since_detect = 0

    def _replenish_focus(self, gray: np.ndarray) -> None:
        """Denser corners (spacing ``focus_min_distance_px``) within ``focus_radius_px`` of the
        focus points, at most ``focus_max_new`` per frame (the quality level is relative to the
        best corner inside that region, so a weakly textured mover still gets corners)."""
        p = self.p
        if self._focus.shape[0] == 0 or p.focus_max_new <= 0:
            return
        h, w = gray.shape
        near = np.zeros(gray.shape, np.uint8)
        xi = np.clip(np.rint(self._focus[:, 0]).astype(np.int64), 0, w - 1)
        yi = np.clip(np.rint(self._focus[:, 1]).astype(np.int64), 0, h - 1)
        near[yi, xi] = 1
        r = max(1, int(round(p.focus_radius_px)))
        near = cv2.dilate(near, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)))
        mask = np.where(near > 0, self._free_mask(gray.shape, p.focus_min_distance_px), 0).astype(np.uint8)
        self._detect(gray, mask, p.focus_max_new, p.focus_min_distance_px)


def sample_disparity(disparity_px: np.ndarray, confidence: np.ndarray | None, pts: np.ndarray,
                     min_confidence: float, max_spread_px: float, min_disparity_px: float) -> np.ndarray:
    """(N,) float32 disparity bilinearly interpolated at pts (N, 2) px; NaN where any of the 4
    neighbours is invalid or below ``min_confidence``, where their range exceeds ``max_spread_px``
    (a depth edge: the point may belong to either side), or below ``min_disparity_px``."""
    d = np.ascontiguousarray(disparity_px, np.float32)
    c = d if confidence is None else np.ascontiguousarray(confidence, np.float32)
    mc = 0.0 if confidence is None else float(min_confidence)
    return KK.bilinear_disparity(d, c, np.ascontiguousarray(pts, np.float64), mc, float(max_spread_px),
                                 float(min_disparity_px))


def on_depth_edge(disparity_px: np.ndarray, pts: np.ndarray, radius_px: int, spread_px: float,
                  invalid_is_edge: bool) -> np.ndarray:
    """(N,) bool: the (2r+1)² neighbourhood of each point (N, 2) px spans a disparity range
    > spread_px (or holds an invalid disparity, or leaves the image, when ``invalid_is_edge``)."""
    hi, lo, bad = KK.window_disparity_range(disparity_px, np.ascontiguousarray(pts, np.float64), int(radius_px))
    with np.errstate(invalid="ignore"):
        edge = ~((hi - lo) <= spread_px)  # NaN (no valid disparity) counts as an edge
    if invalid_is_edge:
        edge |= bad
    return edge



