"""MLESAC homography: recovery of H and of the outliers, EM γ, and OpenCV's USAC_MAGSAC on the same data."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from casnav.motion.homography import fit_homography_dlt, fit_homography_trimmed, transfer_error
from casnav.motion.mlesac import fit_homography, samples_for_confidence

H_TRUE = np.array([[1.03, 0.02, 4.0], [-0.015, 0.98, -3.0], [1.5e-4, -0.8e-4, 1.0]])
SIGMA = 0.5


def make(rng, n=400, outlier_ratio=0.3):
    src = rng.uniform([0, 0], [320, 240], (n, 2))
    p = np.c_[src, np.ones(n)] @ H_TRUE.T
    dst = p[:, :2] / p[:, 2:] + rng.normal(0, SIGMA, (n, 2))
    out = rng.random(n) < outlier_ratio
    # independent movers: displaced by 5..40 px (well beyond the noise)
    ang = rng.uniform(0, 2 * np.pi, out.sum())
    mag = rng.uniform(5, 40, out.sum())
    dst[out] += np.c_[np.cos(ang), np.sin(ang)] * mag[:, None]
    return src, dst, out


def grid_error(H):
    """Max distance, px, between H and H_TRUE mapping a grid over the 320x240 image."""
    g = np.stack(np.meshgrid(np.linspace(0, 320, 9), np.linspace(0, 240, 7)), -1).reshape(-1, 2)
    pa = np.c_[g, np.ones(len(g))] @ H.T
    pb = np.c_[g, np.ones(len(g))] @ H_TRUE.T
    return np.max(np.linalg.norm(pa[:, :2] / pa[:, 2:] - pb[:, :2] / pb[:, 2:], axis=1))


@pytest.fixture
def data(rng):
    return make(rng)


def test_recovers_h_and_outliers(data, rng):
    src, dst, out = data
    r = fit_homography(src, dst, SIGMA, 320 * 240, rng)
    # H maps the image like H_TRUE, as well as a DLT on the true inliers can (the best a
    # linear fit can do with this noise), and well within a pixel anywhere in the image
    err = grid_error(r.model)
    assert err <= 1.05 * grid_error(fit_homography_dlt(src[~out], dst[~out])) + 0.01
    assert err < 0.5
    flagged = ~r.inliers
    recall = (flagged & out).sum() / out.sum()
    precision = (flagged & out).sum() / flagged.sum()
    assert recall > 0.97 and precision > 0.97
    assert r.samples_used < 300  # stopped at the 0.95 sample count, not the cap


@pytest.mark.parametrize("ratio", [0.1, 0.3, 0.5])
def test_em_gamma_estimates_inlier_ratio(ratio):
    src, dst, out = make(np.random.default_rng(7), n=600, outlier_ratio=ratio)
    r = fit_homography(src, dst, SIGMA, 320 * 240, np.random.default_rng(1))
    assert abs(r.gamma - (1 - out.mean())) < 0.03


def test_sample_count_for_095():
    assert samples_for_confidence(0.5, 4, 0.95) == 47
    assert samples_for_confidence(0.9, 4, 0.95) == 3


def test_agrees_with_opencv_usac_magsac(data, rng):
    src, dst, out = data
    r = fit_homography(src, dst, SIGMA, 320 * 240, rng)
    Hcv, mask = cv2.findHomography(src.astype(np.float32), dst.astype(np.float32), cv2.USAC_MAGSAC, 3 * SIGMA,
                                   maxIters=1000, confidence=0.999)
    cv_in = mask.ravel().astype(bool)
    ours_in = r.inliers
    agree = np.mean(cv_in == ours_in)
    assert agree > 0.97
    # reprojection error on the true inliers comparable (within 10 %)
    e_ours = np.sqrt(np.mean(transfer_error(r.model, src[~out], dst[~out]) ** 2))
    e_cv = np.sqrt(np.mean(transfer_error(Hcv, src[~out], dst[~out]) ** 2))
    assert e_ours < 1.1 * e_cv + 0.02
    assert e_ours < SIGMA * np.sqrt(2) * 1.1
    assert grid_error(r.model) < grid_error(Hcv) + 0.05


def test_dlt_exact_and_input_checks(rng):
    src = rng.uniform(0, 300, (10, 2))
    p = np.c_[src, np.ones(10)] @ H_TRUE.T
    dst = p[:, :2] / p[:, 2:]
    np.testing.assert_allclose(fit_homography_dlt(src, dst), H_TRUE, rtol=1e-7, atol=1e-9)
    with pytest.raises(ValueError, match="N, 2"):
        fit_homography_dlt(src[:, :1], dst)
    with pytest.raises(ValueError, match=">= 4"):
        fit_homography_dlt(src[:3], dst[:3])


def _reference_trimmed(src, dst, inlier_px, rounds, spread):
    """fit_homography_trimmed written out with the QR-based DLT, one round at a time."""
    keep = np.ones(len(src), bool)
    H = None
    for _ in range(rounds):
        H = fit_homography_dlt(src[keep], dst[keep])
        e = transfer_error(H, src, dst)
        keep = e <= max(inlier_px, spread * np.median(e[keep]))
    return H


@pytest.mark.parametrize("ratio", [0.0, 0.15, 0.3])
def test_the_trimmed_fit_equals_its_reference_and_recovers_h_past_outliers(ratio):
    src, dst, out = make(np.random.default_rng(11), n=300, outlier_ratio=ratio)
    H = fit_homography_trimmed(src, dst, 1.0, 4)
    np.testing.assert_allclose(H, _reference_trimmed(src, dst, 1.0, 4, 2.5), rtol=1e-6, atol=1e-9)
    # as good as a DLT on the true inliers, to a tenth of a pixel over the image
    assert grid_error(H) <= grid_error(fit_homography_dlt(src[~out], dst[~out])) + 0.1
    assert grid_error(H) < 0.5


def test_one_round_of_the_trimmed_fit_is_the_dlt_and_too_few_points_give_none(rng):
    src, dst, _ = make(rng, n=50, outlier_ratio=0.0)
    np.testing.assert_allclose(fit_homography_trimmed(src, dst, 1.0, 1), fit_homography_dlt(src, dst), rtol=1e-7,
                               atol=1e-10)  # normal equations against a QR: the same least-squares fit
    assert fit_homography_trimmed(src[:3], dst[:3], 1.0) is None
    assert fit_homography_trimmed(np.zeros((10, 2)), np.zeros((10, 2)), 1.0) is None  # one point, ten times
    # collinear points leave H undetermined off their line, but it still maps them onto their matches
    line = np.c_[np.linspace(0, 300, 20), np.linspace(0, 200, 20)]
    H = fit_homography_trimmed(line, line + 2.0, 1.0)
    assert H is not None and transfer_error(H, line, line + 2.0).max() < 1e-6
