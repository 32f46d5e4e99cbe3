"""Homographies between two views: normalised DLT (Hartley) solved by SVD, and transfer error.

The kernels live in ``_mlesac_kernels``; this module is the checked, documented entry point.
"""

from __future__ import annotations

import numpy as np

from casnav.motion import _mlesac_kernels as K


def _pts(a: np.ndarray, name: str) -> np.ndarray:
    a = np.ascontiguousarray(a, np.float64)
    if a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"{name} must be (N, 2) px, got shape {a.shape}")
    return a


def fit_homography_dlt(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """H (3, 3) float64, H[2,2] = 1, least-squares algebraic fit of dst ~ H src.

    src, dst: (N, 2) px, N >= 4. Points are normalised (centroid 0, mean distance √2) before the
    SVD, which is what makes the DLT well conditioned. All-NaN if degenerate.
    """
    src, dst = _pts(src, "src"), _pts(dst, "dst")
    if src.shape != dst.shape or src.shape[0] < 4:
        raise ValueError(f"need >= 4 matching points, got {src.shape} and {dst.shape}")
    return K.dlt_homography(src, dst)


def transfer_error(H: np.ndarray, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """(N,) float64 distance |dst - H·src|, px (inf where H sends a point to infinity)."""
    return np.sqrt(K.transfer_error_sq(np.ascontiguousarray(H, np.float64), _pts(src, "src"), _pts(dst, "dst")))


def fit_homography_trimmed(src: np.ndarray, dst: np.ndarray, inlier_px: float, iterations: int = 4,
                           spread: float = 2.5) -> np.ndarray | None:
    """H (3, 3) float64 of dst ~ H src by trimmed least squares, or None (too few points left,
    or degenerate): the normalised DLT of all points, then ``iterations`` - 1 refits on the points
    whose transfer error is within max(inlier_px, spread × the median error of the last fit's
    points), px. Cheap (a DLT per round) and robust while most points follow the homography,
    for a prediction rather than a verdict (``casnav.motion.klt``; the motion models use MLESAC).
    src, dst: (N, 2) px."""
    src, dst = _pts(src, "src"), _pts(dst, "dst")
    if src.shape != dst.shape:
        raise ValueError(f"need matching points, got {src.shape} and {dst.shape}")
    H = K.trimmed_homography(src, dst, float(inlier_px), int(iterations), float(spread))
    return H if np.isfinite(H[0, 0]) else None
