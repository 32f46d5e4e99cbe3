"""Track slips on periodic texture (casnav.motion.slips) and TrackWindow.forget_history."""

from dataclasses import replace

import cv2
import numpy as np
import pytest

from casnav.motion.egomotion import StereoGeometry
from casnav.motion.klt import TrackWindow
from casnav.motion.params import MotionParams
from casnav.motion.slips import find_slips, static_predictions

W_PX, H_PX = 320, 240
GEOM = StereoGeometry(f_px=200.0, cx=159.5, cy=119.5, fB=20.0, width=W_PX, height=H_PX)
PERIOD_PX = 16      # repeat of the facade-like texture
DEPTH_M = 4.0       # the textured plane's depth: disparity fB / Z = 5 px
SHIFT_PX = -10.0    # image motion of the plane between the frames (camera moving right)


def _step(shift_px: float, depth_m: float = DEPTH_M) -> np.ndarray:
    """Camera motion X_cur = X_prev + t that moves a point at depth_m by shift_px in x."""
    T = np.eye(4)
    T[0, 3] = shift_px * depth_m / GEOM.f_px
    return T


def _periodic_scene(rng: np.random.Generator) -> np.ndarray:
    """(H, 2W) float32 scene: a repeated random tile (period PERIOD_PX) plus a weaker texture of
    its own, so that repeats look alike but are not identical (as real windows and tiles)."""
    tile = cv2.GaussianBlur(rng.uniform(0, 255, (PERIOD_PX, PERIOD_PX)).astype(np.float32), (0, 0), 1.0)
    base = np.tile(tile, (H_PX // PERIOD_PX + 1, 2 * W_PX // PERIOD_PX + 1))[:H_PX, :2 * W_PX]
    own = cv2.GaussianBlur(rng.normal(0, 40, base.shape).astype(np.float32), (0, 0), 1.0)
    return base + own


def _view(scene: np.ndarray, x0_px: float, rng: np.random.Generator) -> np.ndarray:
    """(H, W) uint8 window of the scene starting at column x0_px (sub-pixel), with sensor noise."""
    M = np.float32([[1, 0, x0_px], [0, 1, 0]])
    img = cv2.warpAffine(scene, M, (W_PX, H_PX), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP)
    return np.clip(img + rng.normal(0, 1.0, img.shape), 0, 255).astype(np.uint8)


@pytest.fixture
def facade():
    rng = np.random.default_rng(5)
    scene = _periodic_scene(rng)
    prev = _view(scene, 40.0, rng)
    cur = _view(scene, 40.0 - SHIFT_PX, rng)  # the camera moved: the plane's image moved by SHIFT_PX
    return prev, cur


def _points() -> np.ndarray:
    xs, ys = np.meshgrid(np.arange(60.0, 260.0, 40.0), np.arange(60.0, 200.0, 40.0))
    return np.column_stack((xs.ravel() + 0.3, ys.ravel() + 0.6))


def test_static_predictions_follow_the_camera_motion():
    xy0 = _points()
    d0 = np.full(len(xy0), GEOM.fB / DEPTH_M)
    assert np.allclose(static_predictions(xy0, d0, np.eye(4), GEOM), xy0)
    moved = static_predictions(xy0, d0, _step(SHIFT_PX), GEOM)
    assert np.allclose(moved[:, 0], xy0[:, 0] + SHIFT_PX) and np.allclose(moved[:, 1], xy0[:, 1])
    d0[0] = np.nan  # no depth: no prediction
    assert np.isnan(static_predictions(xy0, d0, _step(SHIFT_PX), GEOM)[0]).all()


def test_a_step_onto_the_next_repeat_is_a_slip(facade):
    prev, cur = facade
    xy0 = _points()
    n = len(xy0)
    true1 = xy0 + [SHIFT_PX, 0.0]
    xy1 = true1.copy()
    slipped_rows = np.arange(n) % 3 == 0
    xy1[slipped_rows, 0] += PERIOD_PX  # LK took the neighbouring repeat
    d0 = np.full(n, GEOM.fB / DEPTH_M)
    var = np.full(n, 2 * 0.5 ** 2)
    found = find_slips(prev, cur, xy0, xy1, d0, var, _step(SHIFT_PX), GEOM, MotionParams())
    assert found.tolist() == slipped_rows.tolist()
    # slip_sigmas = 0 turns the test off
    off = find_slips(prev, cur, xy0, xy1, d0, var, _step(SHIFT_PX), GEOM, replace(MotionParams(), slip_sigmas=0.0))
    assert not off.any()


def test_a_mover_is_not_a_slip(facade):
    prev, cur = facade
    rng = np.random.default_rng(9)
    patch = cv2.GaussianBlur(rng.uniform(0, 255, (40, 40)).astype(np.float32), (0, 0), 1.0).astype(np.uint8)
    prev, cur = prev.copy(), cur.copy()
    mover_shift_px = 30  # beyond the reach of LK started where a static point would be
    noisy = lambda: np.clip(patch + rng.normal(0, 1.0, patch.shape), 0, 255).astype(np.uint8)  # noqa: E731
    prev[100:140, 100:140] = noisy()
    cur[100:140, 100 + mover_shift_px:140 + mover_shift_px] = noisy()
    xy0 = np.array([[110.0, 110.0], [120.0, 120.0], [128.0, 112.0]])
    xy1 = xy0 + [mover_shift_px, 0.0]  # LK followed the mover
    n = len(xy0)
    found = find_slips(prev, cur, xy0, xy1, np.full(n, GEOM.fB / DEPTH_M), np.full(n, 0.5), _step(SHIFT_PX), GEOM,
                       MotionParams())
    assert not found.any()


def test_a_step_within_its_noise_is_not_tested(facade):
    prev, cur = facade
    xy0 = _points()[:4]
    xy1 = xy0 + [SHIFT_PX + 1.0, 0.0]  # 1 px off: 1.4 sigmas of a 0.5-px tracker, nowhere near 5
    found = find_slips(prev, cur, xy0, xy1, np.full(4, GEOM.fB / DEPTH_M), np.full(4, 0.5), _step(SHIFT_PX), GEOM,
                       MotionParams())
    assert not found.any()


def test_slip_parameters_are_checked():
    for bad in (dict(slip_sigmas=-1.0), dict(slip_match_ratio=0.0), dict(slip_min_sep_px=-0.5)):
        with pytest.raises(ValueError, match="slip_"):
            MotionParams(**bad)


def test_forget_history_keeps_only_the_current_frame():
    win = TrackWindow(4)
    win.add(np.array([1, 2]), np.array([[10.0, 10.0], [20.0, 20.0]], np.float32))
    for k in range(3):
        win.advance(win.current_px + 1.0, t_s=0.1 * (k + 1), frame_index=k + 1)
        win.disparity_px[:, -1] = 5.0
    win.forget_history(np.array([True, False]))
    assert np.isnan(win.xy[0, :-1]).all() and np.isnan(win.disparity_px[0, :-1]).all()
    assert np.allclose(win.xy[0, -1], [13.0, 13.0]) and win.disparity_px[0, -1] == 5.0
    assert np.isfinite(win.xy[1]).all() and win.span_frames().tolist() == [1, 4]
