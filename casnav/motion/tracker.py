"""The motion stage: KLT trajectories → background model by MLESAC → temporal evidence.

``track`` needs only the left image (it runs beside the depth computation); ``classify`` takes
the frame's depth map, samples disparity at the tracks, fits the background model between the
oldest usable frame of the window and the current one, judges every track by its normalised
residual and integrates the evidence over time.

Models (``MotionParams.model``):
- ``"stereo6dof"``: camera motion (R, t) by MLESAC over stereo points; residuals in x, y and
  disparity, normalised by tracker and depth noise (see ``egomotion``).
- ``"homography"``: the paper's model, a homography between the first and last frame of the
  window by MLESAC; residual = transfer error / ``homography_sigma_px``.
The stereo ego-motion is estimated in both modes (when depth allows) because later stages need
the camera motion for ground-relative velocities; in homography mode it does not judge points.

Poses are chained: each frame's camera pose (and, for the homography, a reference-to-frame
homography) is the fitted transform from the oldest usable window frame composed with that
frame's pose, so tracks younger than the window are judged over their own span and every
window frame can be expressed in the current camera frame (``track_history``). With
``refine_references`` the motion from the previous frame is refitted to the tracks seen in both
(from the fit's motion) and chains the pose, and the motion from any younger window frame to
now is refitted likewise when a track is judged from there (``cur_from``): composed through two
frames' poses it would carry the errors of many fits.

The window is long (``window_frames``) for far points only: a point's depth change over a few
frames is lost in its stereo noise when its disparity is small (σ_Z/Z = σ_d/d), so a far car
coming closer needs more frames of evidence, while near points are judged over their last
``near_window_frames`` (longer spans there add the drift of the chained poses, and the false
alarms with it).

A track whose last step the camera motion explains better than LK's own match — a slip onto
the next repeat of periodic texture — forgets its past before it is judged (``slips``). On a
low-resolution rig (``relaxed_fb_check``) a track flagged moving passes the next forward–backward
check within ``fb_moving_max_error_px``, since a small mover's few corners straddle its contour;
one that passes only so and whose disparity then jumps slid onto what lies behind it, and is
dropped (``slid_tracks``).

Points on depth edges (``MotionParams.edge_*``): a KLT corner whose window straddles an occluding
contour is no world point (T-junctions slide as the camera moves). It is left out of the
ego-motion fit and, by default ("contour"), judged only across the contour, its flow predicted
with the near surface's disparity (whose sigma is at least that disparity's spread over the
window: the near side slides along the outline, ``contour_spread_noise``) and, by default, not
judged by that disparity itself (``contour_disparity``: it jumps between frames); "skip" leaves
it unjudged (fewest false alarms, but an untextured person is then seen only through its
outline and is lost). A point that was on an edge at its reference frame but is on none now is
also judged by its own depth (``left_edge_own_depth``): T-junctions stay on the contour, so it
is a surface point that lay beside one; on fine rigs every edge point is (``either_side``). Such
a point is also judged by its current depth alone (``left_edge_current_depth``): its reference
disparity lay on the edge, where the matcher fattens the near surface. Beside a near structure
thinner than the LK window (a pole) every window mixes both surfaces, and LK's shift is a blend
of their flows, a static point's at a disparity between the two: the contour judgement then
takes the best reference disparity between the far side's and the near side's
(``thin_edge_interval_steps``).

Default model: "stereo6dof", by measurement on sim clips through the whole pipeline (real depth
stage, objects stage, ``casnav eval``): object F1 0.42 vs 0.25 for the homography, false alarms
16 vs 67 over seven 4-s clips, none vs 6 on the static walk (see the motion issue's closing note).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from casnav.errors import CasnavError
from casnav.motion import _mlesac_kernels as K
from casnav.motion import _klt_kernels as KK
from casnav.motion.egomotion import (StereoGeometry, fit_stereo_motion, invert, refine_window_motion, rigid,
                                     to_matrix)
from casnav.motion.edge_points import implied_reference_disparity, left_edge_tracks, own_depth_alternative
from casnav.motion.evidence import TrackEvidence, birth_priors
from casnav.motion.klt import KLTTracker, on_depth_edge, sample_disparity
from casnav.motion.mlesac import fit_homography
from casnav.motion.params import MotionParams
from casnav.motion.slips import find_slips
from casnav.motion.sparse_disparity import refine_track_disparities
from casnav.rig import Rig
from casnav.stereo.desync import (MAX_INTERVAL_S, MIN_INTERVAL_S, synchronised_point_disparity,
                                  track_synchronised_disparity)
from casnav.types import DepthMap, MotionEstimate


@dataclass(frozen=True)
class TrackHistory:
    """Recent trajectories of tracks, expressed in the current camera frame.

    track_ids: (N,) int64. t_s: (W,) float64 frame times of the window columns (NaN = none).
    px: (N, W, 2) float32 left-image positions in each frame, px, NaN = not tracked then.
    points_m: (N, W, 3) float32 3-D position at each frame, moved into the *current* camera frame
        by the estimated camera motion (so a static point's history is constant and a mover's
        history is its motion relative to the ground), metres, NaN = unknown (no depth or pose).
    cur_from_frame: (W, 4, 4) float64 transform from each frame's camera to the current camera
        (X_cur = T X_then), NaN = unknown.
    """

    track_ids: np.ndarray
    t_s: np.ndarray
    px: np.ndarray
    points_m: np.ndarray
    cur_from_frame: np.ndarray


@dataclass(frozen=True)
class _Fit:
    r2: np.ndarray      # (N,) squared normalised residual of each live track, NaN = not judged
    dof: np.ndarray     # (N,) components behind r2


def image_noise_sigma(gray: np.ndarray) -> float:
    """Image noise 1-sigma, grey levels, of a (H, W) uint8 image by Immerkær's method (1996):
    the mean absolute response to the Laplacian-difference mask, which cancels smooth structure,
    scaled by sqrt(π/2)/6."""
    return float(np.sqrt(np.pi / 2.0) / 6.0 * KK.laplacian_difference_mean_abs(np.ascontiguousarray(gray, np.uint8)))


def texture_disparity_sigma(gray: np.ndarray, pts: np.ndarray, window_px: int, floor_px: float) -> np.ndarray:
    """(N,) float64 disparity 1-sigma, px, of points (N, 2) from their horizontal texture: the
    Cramér–Rao bound of a 1-D shift between two images with independent noise σ_n each,
    var(d) = 2·σ_n² / Σ_window I_x², floored at ``floor_px`` (sub-pixel interpolation error)."""
    if pts.shape[0] == 0:
        return np.zeros(0)
    g = KK.structure_tensors(np.ascontiguousarray(gray, np.uint8), np.ascontiguousarray(pts, np.float64),
                             int(window_px) // 2)
    sn = image_noise_sigma(gray)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.sqrt(2.0) * sn / np.sqrt(g[:, 0])
    s[np.isnan(s)] = np.inf  # no texture and no noise (0/0): unbounded, as no texture is
    return np.maximum(s, floor_px)


def lk_window_mrad(params: MotionParams, f_px: float) -> float:
    """Angle the LK window spans on a rig of focal length ``f_px`` px, mrad."""
    return 1000.0 * params.lk_window_px / float(f_px)


def either_side_judgement(params: MotionParams, f_px: float) -> bool:
    """Whether edge tracks are judged by either side (``edge_either_side``): when the option is
    set, or when the LK window spans less than ``either_side_max_window_mrad`` on a rig of focal
    length ``f_px`` px (a high-resolution camera such as the OAK-D at 640x400)."""
    return bool(params.edge_either_side or lk_window_mrad(params, f_px) < params.either_side_max_window_mrad)


def relaxed_fb_check(params: MotionParams, f_px: float) -> bool:
    """Whether tracks flagged moving get the forward–backward limit ``fb_moving_max_error_px``:
    on rigs of focal length ``f_px`` px where the LK window spans at least
    ``fb_moving_min_window_mrad`` (a low-resolution camera, on which a small mover carries few
    corners; 0 = every rig)."""
    return bool(params.fb_moving_max_error_px > params.fb_max_error_px
                and lk_window_mrad(params, f_px) >= params.fb_moving_min_window_mrad)


def slid_tracks(relaxed: np.ndarray, disparity_prev_px: np.ndarray, sigma_prev_px: np.ndarray,
                disparity_px: np.ndarray, sigma_px: np.ndarray, sigmas: float) -> np.ndarray:
    """(N,) bool: the tracks that passed the forward–backward check only by the relaxed limit
    (``relaxed`` (N,) bool) and whose disparity (N,) px now differs from the previous frame's by
    more than ``sigmas`` times the two frames' sigmas (N,) px in quadrature, or cannot be compared
    (either unknown): they slid across a depth edge onto what lies behind. ``sigmas`` 0 = none."""
    relaxed = np.asarray(relaxed, bool)
    if sigmas <= 0 or not relaxed.any():
        return np.zeros(relaxed.shape, bool)
    with np.errstate(invalid="ignore"):
        step = np.abs(np.asarray(disparity_px, np.float64) - disparity_prev_px)
        same = step <= sigmas * np.hypot(sigma_prev_px, sigma_px)
    return relaxed & ~same


def near_window_start(window_frames: int, params: MotionParams) -> int:
    """First window column a near track may be judged from (0 = the whole window)."""
    nw = params.near_window_frames
    return window_frames - nw if 0 < nw < window_frames else 0


def reference_columns(usable: np.ndarray, disparity_px: np.ndarray, params: MotionParams,
                      on_edge: np.ndarray | None = None) -> np.ndarray:
    """(N,) int64 window column each track is judged from, -1 = not judged.

    usable: (N, W-1) bool, the window frames usable as each track's reference (column W-1 is the
    current frame); disparity_px: (N,) current disparity, px (NaN = none). A track is judged from
    its oldest usable frame, and only when that spans at least ``min_track_frames``; a near
    track (disparity not below ``far_disparity_px``, or unknown) from one of its last
    ``near_window_frames`` frames only (0 = the whole window for all).

    on_edge: (N, W-1) bool, the track lay on a depth edge in that frame (None = not known). With
    ``clean_reference``, a track is judged from its oldest allowed frame off an edge instead,
    when that frame still spans ``clean_reference_min_frames``: there its depth is its own, so
    it is judged in x, y and disparity, while from an edge frame only its image motion across
    the contour can be (a car's corner born on its outline and moving along it looked static)."""
    p = params
    W = usable.shape[1] + 1
    ok = usable
    first = near_window_start(W, p)
    if first > 0:
        ok = usable.copy()
        near = ~(np.asarray(disparity_px) < p.far_disparity_px)
        ok[:, :first] &= ~near[:, None]
    ref = np.where(ok.any(axis=1), ok.argmax(axis=1), -1)
    if on_edge is not None and p.clean_reference:
        clean = ok & ~on_edge
        clean[:, max(W - max(p.min_track_frames, p.clean_reference_min_frames) + 1, 0):] = False
        has = clean.any(axis=1)
        ref[has] = clean[has].argmax(axis=1)
    ref[(ref >= 0) & (W - ref < p.min_track_frames)] = -1
    return ref.astype(np.int64)


class MotionTracker:
    """Sparse independent-motion stage. See the module docstring.

    rig: rectified geometry of the images. seed: seeds the minimal-sample generator, so replays
    are reproducible.
    """

    def __init__(self, rig: Rig, params: MotionParams = MotionParams(), seed: int = 0):
        self.rig = rig
        self.params = params
        self.seed = int(seed)
        self.geom = StereoGeometry.from_rig(rig)
        self.klt = KLTTracker(params)
        self.evidence = TrackEvidence(params)
        self.either_side = either_side_judgement(params, rig.f_px)
        self.relax_fb = relaxed_fb_check(params, rig.f_px)
        self.reset()

    def reset(self) -> None:
        """Forget all tracks, poses and evidence (start of a new stream)."""
        self.klt.reset()
        self.evidence.reset()
        self.rng = np.random.default_rng(self.seed)
        self._prior: tuple[np.ndarray, np.ndarray] | None = None
        self.last_fit = None  # MlesacResult of the last background fit (for inspection)
        self._cur_from = np.full((self.params.window_frames, 4, 4), np.nan)  # see cur_from
        self._fit_column = None
        self._last_step = None  # the last refitted frame-to-frame motion (4, 4), or None
        self._background = np.ones(0, bool)  # (N,) tracks the last fit did not call outliers
        self._right_gray: np.ndarray | None = None  # the last frame's right image, if given (see track)

    @property
    def window(self):
        return self.klt.window

    # ------------------------------------------------------------------ per frame
    def track(self, left_gray: np.ndarray, t_s: float, right_gray: np.ndarray | None = None) -> None:
        """Track into a new frame. left_gray: (H, W) uint8 left image; t_s: capture time, s;
        right_gray: (H, W) uint8 right image of the rectified pair, against which ``classify``
        refines the tracks' disparities (``refine_disparity``; None: the map's as they are)."""
        self.klt.track(left_gray, float(t_s))
        self._gray = left_gray
        self._right_gray = right_gray

    def classify(self, depth: DepthMap, right_offset_s: float = 0.0,
                 offset_rotation: np.ndarray | None = None) -> MotionEstimate:
        """Judge the tracks of the current frame against the background model (see module doc).

        depth: the dense depth of the frame last passed to ``track``. In the result, ``residual``
        is the RMS normalised residual per component (sigmas: x, y and disparity for the stereo
        model, x and y for the homography; NaN = not judged this frame: too young, no depth, or
        an edge point in "skip" mode), ``moving_prob`` the integrated evidence and ``moving``
        its decision; ``ego_R``/``ego_t_m`` the camera motion previous→current (None before a
        fit exists or when it failed).

        right_offset_s: the pair's right capture time minus the left's (``StereoFrame``); when
        not 0 the tracks' disparities are corrected for it (``_synchronised_tracks``), newborn
        ones by ``offset_rotation`` (3, 3), the camera's rotation over that offset, if given."""
        win = self.window
        p = self.params
        if depth.disparity_px.shape != (self.rig.height, self.rig.width):
            h, w = depth.disparity_px.shape[:2]
            raise CasnavError(f"motion: depth map of the frame at t={win.t_s[-1]:.3f}s is {w}x{h} but the "
                              f"calibration is for {self.rig.width}x{self.rig.height}; compute depth with the "
                              f"same rig as the motion tracker")
        cur = win.current_px
        d = sample_disparity(depth.disparity_px, depth.confidence, cur, p.min_confidence,
                             p.max_disparity_spread_px, p.min_disparity_px)
        refined = None
        if p.refine_disparity and self._right_gray is not None:
            d, sd_refined, refined = refine_track_disparities(self._gray, self._right_gray, cur, d,
                                                              np.full(d.shape, np.nan, np.float32),
                                                              depth.disparity_px, p)
        if right_offset_s:
            d = self._synchronised_tracks(cur, d, right_offset_s, offset_rotation)
        sd = self._sigma_disparity(depth, cur, d)
        if refined is not None:
            sd = np.where(refined, sd_refined, sd).astype(np.float32)
        if len(self.klt.relaxed_ids):
            slid = slid_tracks(np.isin(win.ids, self.klt.relaxed_ids), win.disparity_px[:, -2],
                               win.sigma_disparity_px[:, -2], d, sd, p.slide_sigmas)
            if slid.any():
                win.keep(~slid)
                cur, d, sd = win.current_px, d[~slid], sd[~slid]
        win.disparity_px[:, -1] = d
        win.sigma_disparity_px[:, -1] = sd
        on = on_depth_edge(depth.disparity_px, cur, p.edge_radius_px, p.edge_disparity_px, p.edge_invalid)
        win.on_edge[:, -1] = on
        if on.any():
            thin_px = p.lk_window_px + p.thin_edge_fattening_px if p.thin_edge_interval_steps >= 2 else 0
            nrm, dn, df = KK.edge_normals(depth.disparity_px, np.ascontiguousarray(cur[on], np.float64),
                                          p.edge_radius_px, p.min_disparity_px, thin_px)
            win.edge_normal[on, -1] = nrm
            win.near_disparity_px[on, -1] = dn
            win.far_disparity_px[on, -1] = df

        ego = self._fit_ego()
        if ego is not None:
            self._forget_slips(ego)
        if p.model == "stereo6dof":
            fit = self._judge_stereo()
        else:
            fit = self._judge_homography()
        prior = birth_priors(cur, d, win.sigma_disparity_px[:, -1], self.evidence.known_probabilities(win.ids),
                             self.rig.f_px, self.geom.fB, p)
        prob = self.evidence.update(win.ids, fit.r2, fit.dof, prior)
        moving = self.evidence.is_moving(prob)
        self.klt.set_focus(cur[prob > p.focus_prob])
        self.klt.set_moving(win.ids[prob >= p.fb_moving_prob] if self.relax_fb else np.zeros(0, np.int64))
        with np.errstate(divide="ignore", invalid="ignore"):
            depth_m = (self.geom.fB / d).astype(np.float32)
            residual = np.sqrt(fit.r2 / fit.dof).astype(np.float32)
        ego_R, ego_t = (None, None) if ego is None else (ego[:3, :3].copy(), ego[:3, 3].copy())
        return MotionEstimate(points_px=cur.astype(np.float32).copy(), track_ids=win.ids.copy(),
                              depth_m=depth_m, residual=residual, moving_prob=prob.astype(np.float32),
                              moving=moving, ego_R=ego_R, ego_t_m=ego_t, model=p.model)

    def _forget_slips(self, step: np.ndarray) -> None:
        """Forget the past of the tracks whose last step was a slip (``casnav.motion.slips``); the
        previous→current camera motion ``step`` (4, 4) predicts where a static point went."""
        win = self.window
        if len(win) == 0 or self.klt.prev_gray is None:  # find_slips itself is off at slip_sigmas 0
            return
        d0 = np.where(win.on_edge[:, -2], np.nan, win.disparity_px[:, -2])  # an edge point is no world point
        c = win.cov_px2
        var = 0.5 * (c[:, -2, 0] + c[:, -2, 2] + c[:, -1, 0] + c[:, -1, 2])
        slipped = find_slips(self.klt.prev_gray, self._gray, win.xy[:, -2], win.xy[:, -1], d0, var, step,
                             self.geom, self.params)
        if slipped.any():
            win.forget_history(slipped)

    # ------------------------------------------------------------------ depth
    def _synchronised_tracks(self, cur: np.ndarray, d: np.ndarray, offset_s: float,
                             offset_rotation: np.ndarray | None) -> np.ndarray:
        """(N,) track disparities of an unsynchronised pair as a synchronised one would give them
        (``casnav.stereo.desync``): by each track's own image motion since the last frame, which
        also holds for a mover; a track born this frame by the camera's rotation over the offset
        (``offset_rotation``, None: as measured)."""
        win = self.window
        out = d if offset_rotation is None else synchronised_point_disparity(cur, d, self.rig, offset_rotation)
        dt_s = float(win.t_s[-1] - win.t_s[-2]) if win.W > 1 else np.nan
        if len(d) and MIN_INTERVAL_S <= dt_s <= MAX_INTERVAL_S:
            before = win.xy[:, -2, 0]
            out = np.where(np.isfinite(before), track_synchronised_disparity(cur[:, 0], before, dt_s, d, offset_s), out)
        return np.asarray(out, np.float32)

    def _sigma_disparity(self, depth: DepthMap, pts: np.ndarray, d: np.ndarray) -> np.ndarray:
        """(N,) disparity 1-sigma px: σ_Z·d²/(f·B) from the map's depth sigma, else the default; with
        ``texture_sigma`` at most the point's own texture bound (a map-wide sigma is right for the
        dense map on average but ~3× too cautious at the textured corners KLT tracks)."""
        s = np.full(d.shape, self.params.sigma_disparity_px, np.float32)
        sz = depth.sigma_depth_m
        if sz is None or pts.shape[0] == 0:
            return s
        h, w = sz.shape
        # np.minimum(np.maximum()) clips like np.clip at a quarter of its call cost here
        xi = np.minimum(np.maximum(np.rint(pts[:, 0]).astype(np.int64), 0), w - 1)
        yi = np.minimum(np.maximum(np.rint(pts[:, 1]).astype(np.int64), 0), h - 1)
        with np.errstate(invalid="ignore"):
            from_map = sz[yi, xi] * d * d / np.float32(self.geom.fB)
        ok = np.isfinite(from_map) & (from_map > 0)
        s[ok] = from_map[ok]
        if self.params.texture_sigma and getattr(self, "_gray", None) is not None:
            s = np.fmin(s, texture_disparity_sigma(self._gray, pts, self.params.texture_window_px,
                                                   self.params.sigma_disparity_floor_px).astype(np.float32))
        return s

    # ------------------------------------------------------------------ ego-motion
    def _fit_ego(self) -> np.ndarray | None:
        """Estimate the current frame's pose; returns the previous→current transform (4, 4) or None."""
        win = self.window
        p = self.params
        W = win.W
        self._cur_from = np.full((W, 4, 4), np.nan)
        self._cur_from[-1] = np.eye(4)
        self._fit_column = None  # the window column the background model was fitted from
        self._background = np.ones(len(win), bool)
        if not np.isfinite(win.pose[:-1, 0, 0]).any():  # first judged frame: the reference
            win.pose[-1] = np.eye(4)
            self.last_fit = None
            return None
        cur_d = win.disparity_px[:, -1]
        for c0 in range(W - 1):  # oldest usable column first (longest baseline in time)
            if not np.isfinite(win.pose[c0, 0, 0]):
                continue
            sel = (np.isfinite(win.disparity_px[:, c0]) & np.isfinite(cur_d) & np.isfinite(win.xy[:, c0, 0])
                   & ~win.on_edge[:, c0] & ~win.on_edge[:, -1])
            if sel.sum() < p.min_points:
                continue
            obs0 = np.column_stack((win.xy[sel, c0], win.disparity_px[sel, c0]))
            obs1 = np.column_stack((win.xy[sel, -1], cur_d[sel]))
            res = fit_stereo_motion(obs0, obs1, win.sigma_disparity_px[sel, c0], win.sigma_disparity_px[sel, -1],
                                    self.geom, p.sigma_track_px, self.rng, prior=self._prior,
                                    cov0=win.cov_px2[sel, c0], cov1=win.cov_px2[sel, -1],
                                    confidence=p.confidence, max_samples=p.max_samples,
                                    min_samples=p.min_samples, em_iterations=p.em_iterations,
                                    refine_iterations=p.refine_iterations, min_depth_m=p.min_depth_m)
            if res.model is None:
                continue
            R, t = res.model
            self._prior = (R, t)
            self.last_fit = res
            fitted = to_matrix(R, t)
            self._background = np.ones(len(sel), bool)  # tracks the fit did not call outliers
            self._background[np.flatnonzero(sel)] = res.inliers
            win.pose[-1] = rigid(fitted @ win.pose[c0])
            self._cur_from[c0] = fitted
            self._fit_column = c0
            if p.refine_references and c0 < W - 2 and np.isfinite(win.pose[-2, 0, 0]):
                # chain this frame's pose to the previous frame's by their refitted motion (from
                # the last one: the head moves smoothly at video rates), so that the poses of one
                # window differ by its own frames' motions only
                guess = self._last_step if self._last_step is not None else fitted @ invert(
                    win.pose[-2] @ invert(win.pose[c0]))
                step = self._refined(W - 2, guess)
                if step is not None:
                    self._cur_from[W - 2] = step
                    win.pose[-1] = rigid(step @ win.pose[-2])
                self._last_step = step
            break
        else:
            self.last_fit = None
            self._prior = None
            self._last_step = None
            win.pose[-1] = win.pose[-2]  # no model: assume no motion, judge nothing
            return None
        if not np.isfinite(win.pose[-2, 0, 0]):
            return None
        return self.cur_from(W - 2)

    def cur_from(self, c: int, refit: bool = True) -> np.ndarray:
        """(4, 4) transform from window column ``c``'s camera to the current one (X_cur = T X_c):
        fitted directly (``refine_references`` and ``refit``) when possible, else chained through
        the poses; NaN when unknown. Refits are made on demand, once per frame and column."""
        win = self.window
        T = self._cur_from[c]
        if np.isfinite(T[0, 0]):
            return T
        if not (np.isfinite(win.pose[-1, 0, 0]) and np.isfinite(win.pose[c, 0, 0])):
            return np.full((4, 4), np.nan)
        chained = win.pose[-1] @ invert(win.pose[c])
        if refit and self.params.refine_references and self._fit_column is not None and c > self._fit_column:
            refined = self._refined(c, chained)
            if refined is not None:
                self._cur_from[c] = refined
                return refined
        return chained

    def _refined(self, c: int, guess: np.ndarray) -> np.ndarray | None:
        """(4, 4) motion from window column ``c`` to now fitted directly to the tracks seen in
        both but the fit's outliers, from the chained ``guess``, or None with too few tracks or
        when the refit moved more than ``refine_max_change_m`` from the guess. The motion fitted from
        the oldest frame, composed with that frame's pose, left two frames' poses on different
        chains of fits whose errors grew with the length of the walk and did not cancel: the
        chained motion between them was off by 0.12-0.14 m (median) against 0.017 m from the
        oldest column (sim walker_same_dir s105, 640x400, 4 s). Each pose is now chained to the
        previous frame's by this refit, and every younger column's motion refitted from it."""
        win = self.window
        p = self.params
        rows, n = K.refit_selection(c, win.xy, win.disparity_px, win.on_edge, self._background, p.refine_max_points)
        if n < p.min_points:
            return None
        R, t = refine_window_motion(guess[:3, :3], guess[:3, 3], c, win.xy, win.disparity_px, win.sigma_disparity_px,
                                    win.cov_px2, rows, self.geom, em_iterations=p.em_iterations,
                                    refine_iterations=p.refine_iterations, min_depth_m=p.min_depth_m)
        if not np.linalg.norm(t - guess[:3, 3]) <= p.refine_max_change_m:
            return None  # a refit that left the guess for another motion
        return to_matrix(R, t)

    # ------------------------------------------------------------------ judges
    def _judge_stereo(self) -> _Fit:
        """Residual of every track against the camera motion from a reference frame to now.

        Each track is judged from its oldest usable frame in the window (a near one from
        within its last ``near_window_frames``: ``reference_columns``) and, when
        ``robust_reference`` is on, also from the usable frame midway to now; the smaller
        residual counts, so one bad depth or KLT sample at a reference frame cannot raise a
        point (a mover is inconsistent with both)."""
        win = self.window
        n = len(win)
        r2 = np.full(n, np.nan)
        dof = np.full(n, 3)
        if n == 0 or self.last_fit is None:
            return _Fit(r2, dof)
        usable = self._usable_columns()
        ref = reference_columns(usable, win.disparity_px[:, -1], self.params, win.on_edge[:, :-1])
        r2, dof = self._residuals_from(ref)
        if self.params.robust_reference:
            mid = np.where(ref >= 0, (ref + win.W - 1) // 2, -1)
            rows = np.arange(n)
            ok = (mid > ref) & (mid < win.W - 1)
            ok[ok] = usable[rows[ok], mid[ok]]
            mid[~ok] = -1
            r2b, dofb = self._residuals_from(mid)
            better = np.isfinite(r2b) & ~(r2b / dofb >= r2 / dof)
            r2[better], dof[better] = r2b[better], dofb[better]
        return _Fit(r2, dof)

    def _usable_columns(self) -> np.ndarray:
        """(N, W-1) bool: window frames usable as a track's reference (tracked, with a pose, and
        with depth: its own disparity, or the near side's at a depth edge)."""
        win = self.window
        depth_ok = np.where(win.on_edge[:, :-1], np.isfinite(win.near_disparity_px[:, :-1]),
                            np.isfinite(win.disparity_px[:, :-1]))
        return np.isfinite(win.xy[:, :-1, 0]) & depth_ok & np.isfinite(win.pose[:-1, 0, 0])[None, :]

    def _residuals_from(self, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(r2 (N,), dof (N,)) of each track judged from window column ref[i] (-1 = not judged):
        ``stereo_residuals`` under the camera motion from that column to now; a track on a depth
        edge then or now ("contour" mode) by ``contour_residual_sq`` with the near side's disparity
        (sigma at least its spread over the window, ``contour_spread_noise``), the normal of the
        current frame (else the reference's), and the current disparity only with
        ``contour_disparity``; NaN without a normal or a near-side disparity. With
        ``either_side`` (``either_side_judgement``), an edge track that its own disparity also
        judges keeps whichever of the two judgements has the smaller r²/dof (its own where the
        contour gives none); with ``left_edge_own_depth``, so does one that has left the edge
        (``own_depth_alternative``), and with ``left_edge_current_depth`` such a track may also
        keep its judgement by its current depth (``_judge_by_current_depth``). One kernel call
        (``judge_tracks``), one more per option in use."""
        win = self.window
        p = self.params
        n = len(win)
        if n == 0 or not (ref >= 0).any():
            return np.full(n, np.nan), np.full(n, 3)
        T = np.full((win.W, 4, 4), np.nan)
        far_only = near_window_start(win.W, p)
        for c0 in np.unique(ref[ref >= 0]):
            # columns only far tracks are judged from take the chained motion: a refit's few
            # centimetres are nothing against a far point's depth noise (metres), and each costs
            # ~0.2 ms
            T[c0] = self.cur_from(c0, refit=c0 >= far_only)
        contour = p.edge_points == "contour"
        spread = self._near_disparity_spread() if contour and p.contour_spread_noise else np.zeros(0)
        g = self.geom
        f64 = np.float64
        args = (T, np.ascontiguousarray(ref, np.int64), np.ascontiguousarray(win.xy, f64),
                np.ascontiguousarray(win.disparity_px, f64),
                np.ascontiguousarray(win.sigma_disparity_px, f64), np.ascontiguousarray(win.cov_px2, f64))
        rest = (np.ascontiguousarray(win.edge_normal, f64), np.ascontiguousarray(win.near_disparity_px, f64),
                np.ascontiguousarray(spread, f64), np.ascontiguousarray(win.far_disparity_px, f64))
        consts = (bool(p.contour_disparity), int(p.thin_edge_interval_steps), float(p.sigma_disparity_px), g.f_px,
                  g.cx, g.cy, g.fB)
        r2, dof = K.judge_tracks(*args, np.ascontiguousarray(win.on_edge), *rest, contour, *consts)
        own = own_depth_alternative(ref, win.on_edge, self.either_side, p.left_edge_own_depth) if contour else None
        if own is not None and own.any():
            r2o, dofo = K.judge_tracks(*args, np.zeros(win.on_edge.shape, np.bool_), *rest, False, *consts)
            with np.errstate(invalid="ignore"):
                alt = own & np.isfinite(r2o) & ~(r2o / dofo >= r2 / dof)
            r2, dof = np.where(alt, r2o, r2), np.where(alt, dofo, dof)
        if contour and p.left_edge_current_depth:
            r2c, dofc = self._judge_by_current_depth(ref, T, args, rest, consts)
            with np.errstate(invalid="ignore"):
                alt = np.isfinite(r2c) & ~(r2c / dofc >= r2 / dof)
            r2, dof = np.where(alt, r2c, r2), np.where(alt, dofc, dof)
        return r2, dof

    def _judge_by_current_depth(self, ref: np.ndarray, T: np.ndarray, args: tuple, rest: tuple,
                                consts: tuple) -> tuple[np.ndarray, np.ndarray]:
        """(r2 (N,), dof (N,)) of the tracks on a depth edge at their reference but on none now,
        judged by their current depth alone (``casnav.motion.edge_points``): the image residual
        of the reference position predicted from the current 3-D point (2 dof; the reference's
        disparity, which lay on the edge, is not used); NaN for every other track.
        T, args, rest, consts: as ``_residuals_from`` passes them to ``judge_tracks``."""
        win = self.window
        g = self.geom
        n = len(win)
        d_now = win.disparity_px[:, -1].astype(np.float64)
        sel = left_edge_tracks(ref, win.on_edge, d_now)
        if not sel.any():
            return np.full(n, np.nan), np.full(n, 2)
        rows = np.flatnonzero(sel)
        c = ref[rows]
        # (N, W) float64 copy: each selected track's reference takes the disparity its current depth
        # implies, and its current column none, so the kernel gives the image residual alone
        disp = np.array(args[3])
        disp[rows, c] = implied_reference_disparity(win.current_px[rows], d_now[rows], T[c], g.f_px, g.cx,
                                                    g.cy, g.fB)
        disp[rows, -1] = np.nan
        return K.judge_tracks(T, np.ascontiguousarray(np.where(sel, ref, -1), np.int64), args[2],
                              np.ascontiguousarray(disp), *args[4:], np.zeros(win.on_edge.shape, np.bool_),
                              *rest, False, *consts)

    def _near_disparity_spread(self) -> np.ndarray:
        """(N,) standard deviation over the window of each track's near-side disparity (its own
        where it is not on an edge), px; 0 where it has no finite sample."""
        win = self.window
        hist = np.where(win.on_edge, win.near_disparity_px, win.disparity_px)
        ok = np.isfinite(hist)
        n = ok.sum(axis=1)
        filled = np.where(ok, hist, 0.0)
        mean = filled.sum(axis=1) / np.maximum(n, 1)
        dev = np.where(ok, hist - mean[:, None], 0.0)
        return np.sqrt((dev * dev).sum(axis=1) / np.maximum(n, 1))

    def _judge_homography(self) -> _Fit:
        """The paper's model: MLESAC homography from the oldest window frame with enough tracks to
        the current one. Homographies are chained (like poses) so that tracks younger than the
        window are judged over their own span: H_{j→k} = G_k G_j⁻¹ with G_k = H_{c0→k} G_{c0}.
        Without depth it cannot tell far points, so it keeps to the last ``near_window_frames``
        (its 10-frame window: F1 0.182 / 0.202 on 320x240 seeds 101+102 / 201+202, 192 / 227 false
        alarms per min; its last 6 frames: 0.339 / 0.324, 135 / 135)."""
        win = self.window
        p = self.params
        n = len(win)
        first = near_window_start(win.W, p)
        r2 = np.full(n, np.nan)
        dof = np.full(n, 2)
        if not np.isfinite(win.hom[:-1, 0, 0]).any():
            win.hom[-1] = np.eye(3)
            return _Fit(r2, dof)
        for c0 in range(first, win.W - 1):
            if not np.isfinite(win.hom[c0, 0, 0]):
                continue
            sel = np.isfinite(win.xy[:, c0, 0])
            if sel.sum() < max(p.min_points, 4):
                continue
            res = fit_homography(win.xy[sel, c0], win.xy[sel, -1], p.homography_sigma_px,
                                 float(self.geom.width * self.geom.height), self.rng,
                                 confidence=p.confidence, max_samples=p.max_samples,
                                 min_samples=p.min_samples, em_iterations=p.em_iterations,
                                 refine_iterations=p.refine_iterations, cov=self._hom_cov(sel, c0))
            if res.model is None:
                continue
            G = res.model @ win.hom[c0]
            win.hom[-1] = G / G[2, 2]
            if p.model == "homography":
                self.last_fit = res
            break
        else:
            win.hom[-1] = win.hom[-2]
            return _Fit(r2, dof)
        ok = np.isfinite(win.xy[:, :-1, 0]) & np.isfinite(win.hom[:-1, 0, 0])[None, :]
        ref = reference_columns(ok, np.full(n, np.nan), p)  # no depth: every track is near
        for c0 in np.unique(ref[ref >= 0]):
            sel = ref == c0
            Hj = win.hom[-1] @ np.linalg.inv(win.hom[c0])
            r2[sel] = K.homography_r2(Hj, np.ascontiguousarray(win.xy[sel, c0], np.float64),
                                      np.ascontiguousarray(win.xy[sel, -1], np.float64), self._hom_cov(sel, c0))[0]
        return _Fit(r2, dof)

    def _hom_cov(self, sel: np.ndarray, c0: int) -> np.ndarray:
        """(M, 3) covariance of a homography transfer error: tracker noise of both frames plus
        the model tolerance ``homography_sigma_px`` (isotropic)."""
        win = self.window
        c = win.cov_px2[sel, c0] + win.cov_px2[sel, -1]
        c[:, 0] += self.params.homography_sigma_px ** 2
        c[:, 2] += self.params.homography_sigma_px ** 2
        return np.ascontiguousarray(c)

    # ------------------------------------------------------------------ history for the objects stage
    def track_history(self, track_ids: np.ndarray | None = None) -> TrackHistory:
        """Trajectories of ``track_ids`` (default: all live tracks) in the current camera frame.

        Unknown ids get all-NaN rows. See ``TrackHistory``.
        """
        win = self.window
        ids = win.ids if track_ids is None else np.asarray(track_ids, np.int64)
        n, W = ids.size, win.W
        rows = np.full(n, -1)
        if win.ids.size and n:
            pos = np.clip(np.searchsorted(win.ids, ids), 0, win.ids.size - 1)  # win.ids is increasing
            hit = win.ids[pos] == ids
            rows[hit] = pos[hit]
        px = np.full((n, W, 2), np.nan, np.float32)
        pts = np.full((n, W, 3), np.nan, np.float32)
        T = np.full((W, 4, 4), np.nan)
        valid_pose = np.isfinite(win.pose[:, 0, 0])
        if np.isfinite(win.pose[-1, 0, 0]):
            for c in np.flatnonzero(valid_pose):
                T[c] = self.cur_from(c)
        have = rows >= 0
        px[have] = win.xy[rows[have]]
        g = self.geom
        for c in np.flatnonzero(np.isfinite(T[:, 0, 0])):
            d = np.full(n, np.nan)
            d[have] = win.disparity_px[rows[have], c]
            ok = np.isfinite(d) & np.isfinite(px[:, c, 0])
            if not ok.any():
                continue
            X = K.backproject(np.column_stack((px[ok, c], d[ok])).astype(np.float64), g.f_px, g.cx, g.cy, g.fB)
            pts[ok, c] = X @ T[c, :3, :3].T + T[c, :3, 3]
        return TrackHistory(ids.copy(), win.t_s.copy(), px, pts, T)
