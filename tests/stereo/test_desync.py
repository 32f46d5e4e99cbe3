from dataclasses import replace

import cv2
import numpy as np
import pytest

from casnav.rig import Rig
from casnav.stereo.desync import (MAX_INTERVAL_S, RotationRate, synchronised_disparity, synchronised_point_disparity,
                                  track_synchronised_disparity)

RIG = Rig.from_rectified(220.0, 160.0, 120.0, 0.075, 320, 240)


def _rot(rvec) -> np.ndarray:
    return cv2.Rodrigues(np.asarray(rvec, np.float64))[0]


def _project(X: np.ndarray) -> np.ndarray:
    """(N, 3) camera points -> (N, 2) pixels of RIG."""
    return np.c_[RIG.f_px * X[:, 0] / X[:, 2] + RIG.cx, RIG.f_px * X[:, 1] / X[:, 2] + RIG.cy]


def test_a_synchronised_pair_is_left_alone():
    d = np.random.default_rng(0).uniform(0, 30, (240, 320)).astype(np.float32)
    d[5, 7] = np.nan
    out = synchronised_disparity(d, RIG, np.eye(3))
    assert np.isnan(out[5, 7])
    np.testing.assert_allclose(out[np.isfinite(d)], d[np.isfinite(d)], atol=1e-4)


def test_the_rotation_between_the_captures_is_taken_out_of_the_disparity():
    """Points at random depths, the right camera turned (yaw, pitch, roll) before its capture:
    the disparity read off the late right image (at the left pixel's row) is corrected back to
    the true one, to the precision the row misalignment leaves (sub-0.01 px here)."""
    rng = np.random.default_rng(1)
    R_delta = _rot([0.002, -0.004, 0.001])  # ~0.5 rad/s for 8 ms, mostly yaw
    B = np.array([RIG.baseline_m, 0.0, 0.0])
    # left pixels at integer positions, depths 1.5-30 m
    flat = rng.choice(300 * 220, 400, replace=False)  # (distinct pixels)
    xs, ys = 10 + flat % 300, 10 + flat // 300
    Z = rng.uniform(1.5, 30.0, 400)
    X = np.c_[(xs - RIG.cx) * Z / RIG.f_px, (ys - RIG.cy) * Z / RIG.f_px, Z]
    true_d = RIG.f_px * RIG.baseline_m / Z
    late = _project((R_delta @ (X - B).T).T)  # the right camera rotated about its centre
    measured = xs - late[:, 0]  # what a matcher reads on the left pixel's row
    d = np.full((240, 320), np.nan, np.float32)
    d[ys, xs] = measured
    out = synchronised_disparity(d, RIG, R_delta)[ys, xs]
    err_before = np.abs(measured - true_d)
    err_after = np.abs(out - true_d)
    assert np.median(err_before) > 0.8  # ~f * 0.004 rad
    assert err_after.max() < 0.01, err_after.max()


def test_points_are_corrected_as_the_map_and_tracks_by_their_own_motion():
    rng = np.random.default_rng(2)
    d = rng.uniform(0.5, 20, (240, 320)).astype(np.float32)
    R = _rot([0.001, 0.003, -0.002])
    pts = np.array([[3.0, 7.0], [160.0, 120.0], [301.0, 222.0]], np.float32)
    yi, xi = pts[:, 1].astype(int), pts[:, 0].astype(int)
    np.testing.assert_allclose(synchronised_point_disparity(pts, d[yi, xi], RIG, R),
                               synchronised_disparity(d, RIG, R)[yi, xi], atol=1e-5)
    # a point that moved 6 px right in 1/15 s (90 px/s) was 0.72 px further right 8 ms later
    out = track_synchronised_disparity(np.array([106.0, 50.0]), np.array([100.0, np.nan]), 1 / 15,
                                       np.array([4.0, 4.0]), 0.008)
    assert out[0] == pytest.approx(4.72, abs=1e-5) and np.isnan(out[1])


def test_a_rotation_rate_from_the_ego_motion_and_over_an_offset():
    R = _rot([0.0, 0.04, 0.01])  # between two frames 1/15 s apart
    rate = RotationRate.from_ego(R, 1 / 15, 2.0)
    np.testing.assert_allclose(rate.rotvec_radps, [0.0, 0.6, 0.15], atol=1e-9)
    np.testing.assert_allclose(rate.rotation_over(1 / 15), R, atol=1e-12)
    np.testing.assert_allclose(rate.rotation_over(0.008), _rot([0.0, 0.6 * 0.008, 0.15 * 0.008]), atol=1e-12)
    assert RotationRate.from_ego(None, 1 / 15, 2.0) is None  # no ego-motion fitted
    assert RotationRate.from_ego(R, 0.0, 2.0) is None  # frames at one instant
    assert RotationRate.from_ego(R, MAX_INTERVAL_S * 1.5, 2.0) is None  # too long ago to be a rate
    assert RotationRate.from_ego(R, np.inf, 2.0) is None  # no frame before


@pytest.fixture(scope="module")
def unsynced_stand():
    """1.2 s of standing and turning the head, the right camera 8 ms late, and the same synchronised."""
    from casnav.sim.params import SimParams
    from casnav.sim.render import render_scenario

    late = render_scenario("static_stand", 101, 320, 240, 15.0, 1.2, replace(SimParams(), right_time_offset_s=0.008))
    synced = render_scenario("static_stand", 101, 320, 240, 15.0, 1.2)
    return late.rig, list(late.frames()), list(synced.frames())  # (rendered once: three runs read them)


def _depth_errors(rig, frames, correct: bool) -> tuple[float, float]:
    """Mean bad-1 (%) and MAE (px) of the processor's depth maps of ``frames`` against GT, from frame 3 on."""
    from casnav.config import Config
    from casnav.evaluate.depth_metrics import disparity_metrics
    from casnav.pipeline.process import FrameProcessor

    cfg = Config()
    cfg = replace(cfg, depth=replace(cfg.depth, unsync_correction=correct))
    out = []
    with FrameProcessor(rig, cfg) as proc:
        for i, f in enumerate(frames):
            r = proc.process(f)
            if i >= 3:
                s = disparity_metrics(r.depth.disparity_px, f.gt.disparity_px)["all"]
                out.append((s["bad1"], s["mae_px"]))
    return tuple(np.mean(out, axis=0))


def test_the_pipeline_corrects_an_unsynchronised_pair_with_its_own_ego_motion(unsynced_stand):
    """The sim's head turns at up to ~0.5 rad/s; with the right camera 8 ms late the depth maps
    err far more; corrected with the rotation rates of the motion stage's ego-motion most of that
    is won back. These 1.2 s: bad-1 6.9 % synchronised, 11.1 late, 8.8 corrected; MAE 0.397,
    0.510, 0.432 px (the 4 s clip: 7.8 / 14.5 / 9.3 %, 0.423 / 0.594 / 0.448 px)."""
    rig, late, synced = unsynced_stand
    assert all(f.right_offset_s == 0.008 for f in late)
    bad1_sync, mae_sync = _depth_errors(rig, synced, True)
    bad1_raw, mae_raw = _depth_errors(rig, late, False)
    bad1_corr, mae_corr = _depth_errors(rig, late, True)
    assert bad1_raw > bad1_sync + 3.0 and mae_raw > mae_sync + 0.08, (bad1_sync, bad1_raw, mae_sync, mae_raw)
    # a good part of the damage is undone
    assert bad1_corr < bad1_raw - 0.4 * (bad1_raw - bad1_sync), (bad1_sync, bad1_raw, bad1_corr)
    assert mae_corr < mae_raw - 0.5 * (mae_raw - mae_sync), (mae_sync, mae_raw, mae_corr)
