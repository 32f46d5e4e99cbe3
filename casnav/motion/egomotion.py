"""Stereo 6-DOF ego-motion: the camera motion (R, t) between two frames of the window, fitted by
MLESAC over tracked points with stereo depth, and residuals normalised by their uncertainty.

A point seen at (x0, y0) with disparity d0 in the earlier frame is back-projected
(Z0 = f·B/d0), moved by X1 = R X0 + t and projected: predicted (x, y, d) in the current frame
(the flow F' = K R K⁻¹ x + K t / z of a static point). The residual is the measured minus the
predicted (x, y, d), each component divided by its 1-sigma, which combines the tracker noise of
both frames with the depth noise (σ_Z = Z²σ_d/(f·B), i.e. σ_d in disparity) propagated through
the prediction. Using the disparity residual is what catches a walker at the wearer's pace: it
keeps its depth while the static street, and so the prediction, comes closer.

Minimal solver: 3 points, Gauss–Newton on their normalised (x, y, d) residuals from a prior motion
(3-D→2-D plus disparity; a 3-D→3-D fit would let far points' noisy depth corrupt the sample).
Hypotheses are scored by the MLESAC mixture likelihood; the best is refined by Gauss–Newton on
the normalised residuals of all points, weighted by the inlier posterior.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from casnav.motion import _mlesac_kernels as K
from casnav.motion.mlesac import MlesacResult, draw_samples, isotropic_cov
from casnav.rig import Rig

_GN_STEP = 1e-6  # finite-difference step of the Gauss–Newton Jacobian (rad, m)
_MIN_NLL_IMPROVEMENT = 1e-3  # the refinement stops once a pass gains less negative log-likelihood


@dataclass(frozen=True)
class StereoGeometry:
    """Rectified left-camera geometry: f_px, principal point (cx, cy) px, fB = f·baseline px·m,
    image size (width, height) px."""

    f_px: float
    cx: float
    cy: float
    fB: float
    width: int
    height: int

    @classmethod
    def from_rig(cls, rig: Rig) -> "StereoGeometry":
        return cls(rig.f_px, rig.cx, rig.cy, rig.f_px * rig.baseline_m, rig.width, rig.height)


def _obs(a: np.ndarray, name: str) -> np.ndarray:
    a = np.ascontiguousarray(a, np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must be (N, 3) (x px, y px, disparity px), got {a.shape}")
    return a


def stereo_residuals(R: np.ndarray, t: np.ndarray, obs0: np.ndarray, obs1: np.ndarray,
                     sd0: np.ndarray, sd1: np.ndarray, geom: StereoGeometry, sigma_px: float,
                     cov0: np.ndarray | None = None,
                     cov1: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normalised residuals of N points under X1 = R X0 + t.

    obs0: (N, 3) (x, y, d) px at the earlier frame, d finite > 0. obs1: (N, 3) at the current
    frame; d may be NaN (then only the image residual counts). sd0, sd1: (N,) disparity 1-sigma px.
    cov0, cov1: (N, 3) (cxx, cxy, cyy) px² KLT localisation covariance in each frame; None =
    isotropic ``sigma_px``.
    Returns comps (N, 3) float64 (x, y, d residuals in sigmas), log_norm (N,) log of the Gaussian
    normaliser, dof (N,) int (3, or 2 where the current disparity is unknown).
    """
    obs0, obs1 = _obs(obs0, "obs0"), _obs(obs1, "obs1")
    cov0, cov1 = _covs(len(obs0), sigma_px, cov0, cov1)
    comps, log_norm = K.stereo_residuals(np.ascontiguousarray(R, np.float64), np.ascontiguousarray(t, np.float64),
                                         obs0, obs1, np.ascontiguousarray(sd0, np.float64),
                                         np.ascontiguousarray(sd1, np.float64), cov0, cov1, geom.f_px, geom.cx,
                                         geom.cy, geom.fB)
    dof = np.where(np.isfinite(obs1[:, 2]), 3, 2)
    return comps, log_norm, dof


def _covs(n, sigma_px, cov0, cov1):
    c0 = isotropic_cov(n, sigma_px) if cov0 is None else np.ascontiguousarray(cov0, np.float64)
    c1 = isotropic_cov(n, sigma_px) if cov1 is None else np.ascontiguousarray(cov1, np.float64)
    return c0, c1


def outlier_log_density(geom: StereoGeometry, dof: int, min_depth_m: float) -> float:
    """Log density of the outliers' uniform distribution for a point of ``dof`` components: over
    the image, and over the disparity range [0, f·B/min_depth_m] where the disparity is measured
    (dof 3)."""
    lo = -np.log(float(geom.width) * float(geom.height))
    if dof == 3:
        lo = lo - np.log(geom.fB / float(min_depth_m))
    return float(lo)


def rotation_vector_to_matrix(w: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of the axis-angle vector w (3,), rad."""
    return cv2.Rodrigues(np.asarray(w, np.float64).reshape(3, 1))[0]


def fit_stereo_motion(obs0: np.ndarray, obs1: np.ndarray, sd0: np.ndarray, sd1: np.ndarray,
                      geom: StereoGeometry, sigma_px: float, rng: np.random.Generator,
                      prior: tuple[np.ndarray, np.ndarray] | None = None,
                      confidence: float = 0.95, max_samples: int = 300, min_samples: int = 10,
                      em_iterations: int = 8, refine_iterations: int = 5, min_depth_m: float = 0.3,
                      min_sample_spread_m: float = 0.1, minimal_iterations: int = 4,
                      cov0: np.ndarray | None = None, cov1: np.ndarray | None = None) -> MlesacResult:
    """MLESAC camera motion X1 = R X0 + t from N >= 3 points with finite disparity in both frames.

    obs0, obs1: (N, 3) (x px, y px, disparity px); sd0, sd1: (N,) disparity 1-sigma px.
    prior: (R, t) the minimal solver starts from (e.g. the previous frame's estimate), else identity.
    min_sample_spread_m: minimal samples whose triangle is smaller than this (side, m) are skipped.
    minimal_iterations: Gauss–Newton steps of the minimal solver.
    cov0, cov1: (N, 3) KLT localisation covariances px² (None = isotropic ``sigma_px``).
    Returns an MlesacResult whose model is (R (3,3) float64, t (3,) float64 m), or None.
    """
    obs0, obs1 = _obs(obs0, "obs0"), _obs(obs1, "obs1")
    n = obs0.shape[0]
    if n < 3:
        raise ValueError(f"stereo ego-motion needs >= 3 points, got {n}")
    sd0 = np.ascontiguousarray(sd0, np.float64)
    sd1 = np.ascontiguousarray(sd1, np.float64)
    R0, t0 = (np.eye(3), np.zeros(3)) if prior is None else prior
    R0 = np.ascontiguousarray(R0, np.float64)
    t0 = np.ascontiguousarray(t0, np.float64)
    log_out = np.full(n, outlier_log_density(geom, 3, min_depth_m))
    samples = draw_samples(rng, n, 3, max_samples)
    f, cx, cy, fB = geom.f_px, geom.cx, geom.cy, geom.fB
    cov0, cov1 = _covs(n, sigma_px, cov0, cov1)
    R, t, g, nll, used = K.mlesac_rigid(obs0, obs1, sd0, sd1, cov0, cov1, f, cx, cy, fB, log_out, samples,
                                        float(confidence), int(em_iterations), int(min_samples),
                                        float(min_sample_spread_m), R0, t0, int(minimal_iterations), _GN_STEP)
    if not np.isfinite(R[0, 0]):
        nan = np.full(n, np.nan)
        return MlesacResult(None, 0.0, np.inf, nan, nan, log_out, np.zeros(n), np.zeros(n, bool), 3, int(used))

    R, t, r2, log_in, g, nll = K.refine_rigid(R, t, obs0, obs1, sd0, sd1, cov0, cov1, f, cx, cy, fB, log_out,
                                              int(em_iterations), int(refine_iterations), _GN_STEP,
                                              _MIN_NLL_IMPROVEMENT)
    post = K.inlier_posterior(log_in, log_out, float(g))
    return MlesacResult((R, t), float(g), float(nll), r2, log_in, log_out, post, post > 0.5, 3, int(used))


def refine_stereo_motion(R: np.ndarray, t: np.ndarray, obs0: np.ndarray, obs1: np.ndarray, sd0: np.ndarray,
                         sd1: np.ndarray, geom: StereoGeometry, sigma_px: float, em_iterations: int = 8,
                         refine_iterations: int = 5, min_depth_m: float = 0.3, cov0: np.ndarray | None = None,
                         cov1: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """The camera motion X1 = R X0 + t refined from a close initial guess (R, t) by the same
    EM-weighted Gauss–Newton as the last step of ``fit_stereo_motion``, without sampling: for
    a pair of frames whose motion is already known approximately (chained through others).
    Arguments as for ``fit_stereo_motion``. Returns (R, t) or None with fewer than 3 points."""
    obs0, obs1 = _obs(obs0, "obs0"), _obs(obs1, "obs1")
    n = obs0.shape[0]
    if n < 3:
        return None
    cov0, cov1 = _covs(n, sigma_px, cov0, cov1)
    log_out = np.full(n, outlier_log_density(geom, 3, min_depth_m))
    R, t, _, _, _, _ = K.refine_rigid(np.ascontiguousarray(R, np.float64), np.ascontiguousarray(t, np.float64),
                                      obs0, obs1, np.ascontiguousarray(sd0, np.float64),
                                      np.ascontiguousarray(sd1, np.float64), cov0, cov1, geom.f_px, geom.cx,
                                      geom.cy, geom.fB, log_out, int(em_iterations), int(refine_iterations),
                                      _GN_STEP, _MIN_NLL_IMPROVEMENT)
    return R, t


def refine_window_motion(R: np.ndarray, t: np.ndarray, c: int, xy: np.ndarray, disparity_px: np.ndarray,
                         sigma_disparity_px: np.ndarray, cov_px2: np.ndarray, rows: np.ndarray, geom: StereoGeometry,
                         em_iterations: int = 8, refine_iterations: int = 5,
                         min_depth_m: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """``refine_stereo_motion`` of the motion from window column ``c`` to the last one, on the
    tracks ``rows`` (K,) int64 read straight from the window arrays (one kernel call, no
    gathering in Python): xy (N, W, 2) px, disparity_px and sigma_disparity_px (N, W) px,
    cov_px2 (N, W, 3) px²; every selected track must have finite positions and disparities in
    both columns (``_mlesac_kernels.refit_selection``). The same motion as gathering the rows
    into ``refine_stereo_motion``. Returns (R, t)."""
    log_out = outlier_log_density(geom, 3, min_depth_m)
    return K.refit_from_column(np.ascontiguousarray(R, np.float64), np.ascontiguousarray(t, np.float64), int(c),
                               xy, disparity_px, sigma_disparity_px, cov_px2, np.ascontiguousarray(rows, np.int64),
                               geom.f_px, geom.cx, geom.cy, geom.fB, log_out, int(em_iterations),
                               int(refine_iterations), _GN_STEP, _MIN_NLL_IMPROVEMENT)


def compose(T_ab: np.ndarray, T_bc: np.ndarray) -> np.ndarray:
    """(4, 4) transform a→c from a→b and b→c (X_c = T_bc T_ab X_a)."""
    return T_bc @ T_ab


POLAR_TOL = 1e-14        # nearest_rotation: max |RᵀR − I| at which R counts as a rotation
POLAR_MAX_STEPS = 6      # Newton–Schulz steps before falling back to the SVD
POLAR_NEAR = 0.25        # max |RᵀR − I| below which the Newton–Schulz iteration is used (it converges there)


def nearest_rotation(R: np.ndarray) -> np.ndarray:
    """(3, 3) float64 rotation nearest to R (Frobenius norm: its polar factor, det +1). Poses are
    chained from fitted motions frame after frame and inverted by transposing their rotation
    (``invert``); without this projection the chains' rounding error is amplified round after
    round until the poses overflow (a looping clip with dropped frames did so within ~200
    frames: singular values 1.000006 after 100 frames, 46 after 207). The matrices met here are
    rotations up to rounding, for which Newton–Schulz steps give the polar factor in ~2 µs per
    call from Python (``K.polar_rotation``); an SVD (~30 µs in the stage) handles anything else."""
    R = np.ascontiguousarray(R, np.float64)
    if not np.isfinite(R).all():
        return R.copy()  # NaN (no motion known) stays NaN
    X, ok = K.polar_rotation(R, POLAR_TOL, POLAR_MAX_STEPS, POLAR_NEAR)
    if ok:
        return X
    U, _, Vt = np.linalg.svd(R)
    if np.linalg.det(U @ Vt) < 0:
        U[:, -1] = -U[:, -1]
    return U @ Vt


def to_matrix(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(4, 4) homogeneous transform of X' = R X + t, R projected onto the rotations
    (``nearest_rotation``)."""
    T = np.eye(4)
    T[:3, :3] = nearest_rotation(R)
    T[:3, 3] = t
    return T


def rigid(T: np.ndarray) -> np.ndarray:
    """(4, 4) copy of a transform with its rotation block projected onto the rotations; NaN stays NaN."""
    out = np.array(T, np.float64)
    if np.isfinite(out[:3, :3]).all():
        out[:3, :3] = nearest_rotation(out[:3, :3])
    return out


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid (4, 4) transform."""
    Ti = np.eye(4)
    Ti[:3, :3] = T[:3, :3].T
    Ti[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return Ti
