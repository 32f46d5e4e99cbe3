"""MLESAC (Torr & Zisserman 2000) as used by Hannuna et al. (2009).

Random minimal samples give hypotheses; each is scored by the likelihood of a mixture of a
Gaussian for inliers and a uniform for outliers, with the mixing parameter γ found by EM for that
hypothesis; the number of samples is set so that one is all-inlier with probability 0.95 given the
best γ so far. The best hypothesis is refined on its inliers. Outliers = points whose posterior of
being an inlier is below 1/2: the independently moving points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from casnav.motion import _mlesac_kernels as K


@dataclass(frozen=True)
class MlesacResult:
    """Outcome of one MLESAC fit over N correspondences.

    model: the fitted model (a (3, 3) homography, or (R (3,3), t (3,)) for a camera motion); None if
        no hypothesis was valid.
    gamma: EM estimate of the inlier fraction. nll: negative log-likelihood of the mixture.
    r2: (N,) float64 squared residual in sigmas. log_in: (N,) log inlier density. log_out: (N,) log
        outlier density. inlier_prob: (N,) posterior probability of being an inlier.
    inliers: (N,) bool, inlier_prob > 0.5. dof: residual dimension per point.
    samples_used: minimal samples drawn.
    """

    model: object
    gamma: float
    nll: float
    r2: np.ndarray
    log_in: np.ndarray
    log_out: np.ndarray
    inlier_prob: np.ndarray
    inliers: np.ndarray
    dof: int
    samples_used: int


def draw_samples(rng: np.random.Generator, n_points: int, sample_size: int, count: int) -> np.ndarray:
    """(count, sample_size) int64 random indices in [0, n_points) (duplicates are skipped by the kernels)."""
    return rng.integers(0, n_points, size=(count, sample_size), dtype=np.int64)


def inlier_posterior(log_in: np.ndarray, log_out: np.ndarray, gamma: float) -> np.ndarray:
    """(N,) posterior γ·p_in / (γ·p_in + (1-γ)·p_out), computed in the log domain."""
    return K.inlier_posterior(np.ascontiguousarray(log_in, np.float64), np.ascontiguousarray(log_out, np.float64),
                              float(gamma))


def samples_for_confidence(gamma: float, sample_size: int, confidence: float) -> int:
    """Minimal samples needed so that one is all-inlier with probability ``confidence``."""
    return int(K.samples_needed(float(gamma), int(sample_size), float(confidence)))


def isotropic_cov(n: int, sigma_px: float) -> np.ndarray:
    """(n, 3) (cxx, cxy, cyy) px² of an isotropic 1-sigma ``sigma_px``."""
    c = np.zeros((n, 3))
    c[:, 0] = c[:, 2] = float(sigma_px) ** 2
    return c


def fit_homography(src: np.ndarray, dst: np.ndarray, sigma_px: float, area_px2: float,
                   rng: np.random.Generator, confidence: float = 0.95, max_samples: int = 300,
                   min_samples: int = 10, em_iterations: int = 8,
                   refine_iterations: int = 5, cov: np.ndarray | None = None) -> MlesacResult:
    """MLESAC homography dst ~ H src.

    src, dst: (N, 2) px (N >= 4). sigma_px: 1-sigma of an inlier's transfer error per coordinate,
    used when ``cov`` is None; cov: (N, 3) (cxx, cxy, cyy) px² per-point covariance of an
    inlier's transfer error. area_px2: area over which outliers are uniform (the image), px².
    The best hypothesis is re-fitted by normalised DLT on its inliers until the set is stable.
    """
    src = np.ascontiguousarray(src, np.float64)
    dst = np.ascontiguousarray(dst, np.float64)
    n = src.shape[0]
    if n < 4:
        raise ValueError(f"MLESAC homography needs >= 4 points, got {n}")
    log_out_c = -float(np.log(area_px2))
    cov = isotropic_cov(n, sigma_px) if cov is None else np.ascontiguousarray(cov, np.float64)
    samples = draw_samples(rng, n, 4, max_samples)
    H, g, nll, used = K.mlesac_homography(src, dst, cov, log_out_c, samples,
                                          float(confidence), int(em_iterations), int(min_samples))
    log_out = np.full(n, log_out_c)
    if not np.isfinite(H[0, 0]):
        nan = np.full(n, np.nan)
        return MlesacResult(None, 0.0, np.inf, nan, nan, log_out, np.zeros(n), np.zeros(n, bool), 2, int(used))
    def score(H):
        r2, ld = K.homography_r2(H, src, dst, cov)
        log_in = -np.log(2 * np.pi) - 0.5 * ld - 0.5 * r2
        g, nll = K.em_gamma(log_in, log_out, int(em_iterations), 0.5)
        return r2, log_in, g, nll

    r2, log_in, g, nll = score(H)
    post = inlier_posterior(log_in, log_out, g)
    inl = post > 0.5
    for _ in range(refine_iterations):
        if inl.sum() < 4:
            break
        H2 = K.dlt_homography(src[inl], dst[inl])
        if not np.isfinite(H2[0, 0]):
            break
        r2b, log_inb, gb, nllb = score(H2)
        if nllb > nll:
            break
        H, r2, log_in, g, nll = H2, r2b, log_inb, gb, nllb
        post = inlier_posterior(log_in, log_out, g)
        new = post > 0.5
        if np.array_equal(new, inl):
            break
        inl = new
    return MlesacResult(H, float(g), float(nll), r2, log_in, log_out, post, post > 0.5, 2, int(used))
