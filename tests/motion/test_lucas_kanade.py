"""Pyramids built once per frame, and LK on them, give what OpenCV's own LK gives."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from casnav.motion import lucas_kanade as L


def _texture(seed, h, w):
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), 1.2)
    return cv2.normalize(img, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)


@pytest.mark.parametrize("w, h, win, max_levels", [(320, 240, 9, 3), (640, 400, 15, 4), (50, 30, 9, 3), (12, 12, 9, 2)])
def test_levels_and_padding_are_opencvs(w, h, win, max_levels):
    img = _texture(w + h, h, w)
    p = L.build_pyramid(img, win, max_levels)
    levels, _ = cv2.buildOpticalFlowPyramid(img, (win, win), max_levels, withDerivatives=False)
    assert p.levels == levels == L.pyramid_levels(w, h, win, max_levels)
    level = img
    for k in range(p.levels + 1):
        if k:
            level = cv2.pyrDown(level)
        off, stride, lh, lw = p.geom[k]
        assert (lh, lw) == level.shape
        right = stride - lw - win
        view = slice(off, off + (lh + 2 * win) * stride)
        np.testing.assert_array_equal(p.image[view].reshape(-1, stride),
                                      cv2.copyMakeBorder(level, win, win, win, right, cv2.BORDER_REFLECT_101))
        for got, (ox, oy) in ((p.dx, (1, 0)), (p.dy, (0, 1))):
            want = cv2.copyMakeBorder(cv2.Scharr(level, cv2.CV_16S, ox, oy), win, win, win, right, cv2.BORDER_CONSTANT,
                                      value=0)
            np.testing.assert_array_equal(got[view].reshape(-1, stride), want)


def test_a_reused_pyramid_is_rebuilt_in_place_and_one_of_another_size_is_not_reused():
    a, b = _texture(1, 60, 80), _texture(2, 60, 80)
    pa = L.build_pyramid(a, 9, 2)
    buf = pa.image
    pb = L.build_pyramid(b, 9, 2, reuse=pa)
    assert pb.image is buf
    fresh = L.build_pyramid(b, 9, 2)
    for x, y in ((pb.image, fresh.image), (pb.dx, fresh.dx), (pb.dy, fresh.dy)):
        np.testing.assert_array_equal(x, y)
    other = L.build_pyramid(_texture(3, 40, 80), 9, 2, reuse=pb)
    assert other.image is not buf and other.size == (80, 40)


def test_tracks_agree_with_opencvs_lk_on_a_warped_noisy_texture():
    h, w = 240, 320
    a = _texture(4, h, w)
    m = cv2.getRotationMatrix2D((w / 2, h / 2), 1.5, 1.02)
    m[:, 2] += (2.3, -1.1)
    b = cv2.warpAffine(a, m, (w, h), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT_101)
    b = np.clip(b + np.random.default_rng(5).normal(0, 2, b.shape), 0, 255).astype(np.uint8)
    pts = cv2.goodFeaturesToTrack(a, 400, 0.01, 7).reshape(-1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 10, 0.01)
    want, st_cv, _ = cv2.calcOpticalFlowPyrLK(a, b, pts.reshape(-1, 1, 2), None, winSize=(9, 9), maxLevel=3, criteria=crit)
    got, st = L.track(L.build_pyramid(a, 9, 3), L.build_pyramid(b, 9, 3), pts, 10, 0.01)
    st_cv = st_cv.ravel().astype(bool)
    assert (st == st_cv).mean() >= 0.99
    d = np.linalg.norm(got - want.reshape(-1, 2), axis=1)[st & st_cv]
    assert np.median(d) < 0.005 and np.percentile(d, 95) < 0.02  # OpenCV's fixed point against float32
    truth = pts @ m[:, :2].T + m[:, 2]  # and both find the warp as well (a 9 px window's translation
    inside = st & st_cv & (pts.min(axis=1) > 12) & (pts[:, 0] < w - 12) & (pts[:, 1] < h - 12)  # model: ~0.05 px)
    err = np.median(np.linalg.norm(got[inside] - truth[inside], axis=1))
    err_cv = np.median(np.linalg.norm(want.reshape(-1, 2)[inside] - truth[inside], axis=1))
    assert err < 0.1 and err <= 1.05 * err_cv


def test_pyramids_of_different_frames_or_settings_and_colour_images_are_refused():
    a = _texture(6, 60, 80)
    with pytest.raises(ValueError, match="differ"):
        L.track(L.build_pyramid(a, 9, 2), L.build_pyramid(a, 7, 2), np.zeros((1, 2), np.float32), 10, 0.01)
    with pytest.raises(ValueError, match="differ"):
        L.track(L.build_pyramid(a, 9, 2), L.build_pyramid(a[:50], 9, 2), np.zeros((1, 2), np.float32), 10, 0.01)
    with pytest.raises(ValueError, match="uint8"):
        L.build_pyramid(np.dstack([a] * 3), 9, 2)


@pytest.mark.parametrize("w, h, win, max_levels", [(320, 240, 9, 3), (641, 401, 15, 4), (17, 13, 9, 3), (5, 3, 1, 2)])
def test_derivatives_are_opencvs_float32_scharr_bit_for_bit(w, h, win, max_levels):
    """The pyramid's derivatives (a lane-vector kernel) carry the very bits of cv2.Scharr into
    CV_32F (no -0.0 either), on texture, on saturated and flat patches, in a reused buffer."""
    img = _texture(w * h, h, w)
    img[: h // 3, : w // 3] = 255
    img[h // 2:, w // 2:] = 0
    old = L.build_pyramid(_texture(1, h, w), win, max_levels)
    p = L.build_pyramid(img, win, max_levels, reuse=old)
    level = img
    for k in range(p.levels + 1):
        if k:
            level = cv2.pyrDown(level)
        off, stride, lh, lw = p.geom[k]
        right = stride - lw - win
        view = slice(off, off + (lh + 2 * win) * stride)
        for got, (ox, oy) in ((p.dx, (1, 0)), (p.dy, (0, 1))):
            want = cv2.copyMakeBorder(cv2.Scharr(level, cv2.CV_32F, ox, oy), win, win, win, right,
                                      cv2.BORDER_CONSTANT, value=0)
            np.testing.assert_array_equal(got[view].reshape(-1, stride).view(np.uint32), want.view(np.uint32))
