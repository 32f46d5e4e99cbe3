"""Stereo 6-DOF ego-motion on synthetic points: known (R, t), depth noise ∝ Z², movers, the walker."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from casnav.motion import _mlesac_kernels as K
from casnav.motion.egomotion import (fit_stereo_motion, invert, refine_stereo_motion, refine_window_motion,
                                     stereo_residuals, to_matrix)
from casnav.motion.mlesac import fit_homography
from tests.motion.synth import GEOM, noisy, project, rotation, street_points

SIGMA_PX = 0.5   # tracker noise, px
SIGMA_D = 0.25   # disparity noise, px (depth noise σ_Z = Z²σ_d/(fB))
STEP_M = 0.64    # the window: 8 frames at 15 fps walking 1.2 m/s


@pytest.fixture(scope="module")
def scene():
    """Camera walks 0.4 m forward while turning its head; a car crosses; a walker walks ahead at
    the wearer's pace (constant depth); a cyclist rides away."""
    rng = np.random.default_rng(11)
    X = street_points(rng, 500)
    R = rotation(0.01, 0.06, -0.01)           # head yaw ≈ 3.4°, some pitch/roll
    t = np.array([0.02, -0.015, -STEP_M])     # X_cur = R X_prev + t: camera moved forward
    Xc = X @ R.T + t
    car = np.c_[rng.uniform(-2.5, -1.0, 40), rng.uniform(0.4, 1.4, 40), rng.uniform(8, 9, 40)]
    car_c = (car + [0.6, 0, 0]) @ R.T + t     # crosses at 1.5 m/s
    # walker ahead, in the camera's path: moves with the camera, so keeps its depth
    walker = np.c_[rng.uniform(0.3, 0.8, 40), rng.uniform(-0.3, 1.5, 40), rng.uniform(4.0, 4.3, 40)]
    walker_c = (walker + [0, 0, STEP_M]) @ R.T + t
    obs0 = np.r_[project(X), project(car), project(walker)]
    obs1 = np.r_[project(Xc), project(car_c), project(walker_c)]
    label = np.r_[np.zeros(len(X)), np.ones(len(car)), 2 * np.ones(len(walker))].astype(int)
    o0 = noisy(obs0, rng, SIGMA_PX / np.sqrt(2), SIGMA_D)
    o1 = noisy(obs1, rng, SIGMA_PX / np.sqrt(2), SIGMA_D)
    keep = (o0[:, 2] > 0.3) & (o1[:, 2] > 0.3)
    return dict(o0=o0[keep], o1=o1[keep], label=label[keep], R=R, t=t)


def test_recovers_camera_motion_and_movers(scene):
    s = scene
    n = len(s["o0"])
    sd = np.full(n, SIGMA_D)
    r = fit_stereo_motion(s["o0"], s["o1"], sd, sd, GEOM, SIGMA_PX / np.sqrt(2), np.random.default_rng(0))
    R, t = r.model
    ang = np.degrees(np.arccos(np.clip((np.trace(R @ s["R"].T) - 1) / 2, -1, 1)))
    assert ang < 0.1
    assert np.linalg.norm(t - s["t"]) < 0.03      # 3 cm of 0.4 m
    moving = s["label"] > 0
    flagged = ~r.inliers
    assert (flagged & ~moving).sum() <= 0.02 * (~moving).sum()  # few static points flagged
    assert flagged[s["label"] == 1].mean() > 0.95  # the crossing car
    assert flagged[s["label"] == 2].mean() > 0.8   # the walker keeping its depth
    assert abs(r.gamma - (~moving).mean()) < 0.05


def _reference_selection(c, xy, disp, on_edge, background, max_points):
    """The refit's track selection as numpy says it (mask, then evenly spread by linspace)."""
    sel = (np.isfinite(disp[:, c]) & np.isfinite(disp[:, -1]) & np.isfinite(xy[:, c, 0])
           & ~on_edge[:, c] & ~on_edge[:, -1] & background)
    idx = np.flatnonzero(sel)
    if idx.size > max_points:
        idx = idx[np.linspace(0, idx.size - 1, max_points).astype(np.int64)]
    return idx, int(sel.sum())


@pytest.mark.parametrize("max_points", [3, 7, 150, 1000])
def test_window_refit_equals_the_gathered_refit(scene, max_points):
    """refit_selection + refine_window_motion read the window arrays in place and give exactly the
    selection and the motion of gathering the rows in numpy into refine_stereo_motion."""
    s = scene
    rng = np.random.default_rng(5)
    n, W, c = len(s["o0"]), 6, 2
    xy = np.full((n, W, 2), np.nan, np.float32)
    disp = np.full((n, W), np.nan, np.float32)
    xy[:, c], disp[:, c] = s["o0"][:, :2], s["o0"][:, 2]
    xy[:, -1], disp[:, -1] = s["o1"][:, :2], s["o1"][:, 2]
    disp[rng.random(n) < 0.1, c] = np.nan             # no depth then
    disp[rng.random(n) < 0.1, -1] = np.nan            # or now
    xy[rng.random(n) < 0.05, c] = np.nan              # not tracked then
    on_edge = rng.random((n, W)) < 0.05
    background = rng.random(n) > 0.1
    sd = rng.uniform(0.1, 0.3, (n, W)).astype(np.float32)
    cov = np.tile(rng.uniform(0.05, 0.2, (n, 1, 1)), (1, W, 3)) * np.array([1.0, 0.1, 1.2])
    rows, count = K.refit_selection(c, xy, disp, on_edge, background, max_points)
    ref_rows, ref_count = _reference_selection(c, xy, disp, on_edge, background, max_points)
    assert count == ref_count and np.array_equal(rows, ref_rows)
    R0, t0 = rotation(0.0, 0.05, 0.0), np.array([0.0, 0.0, -0.6])
    R, t = refine_window_motion(R0, t0, c, xy, disp, sd, cov, rows, GEOM)
    g = lambda a, col: a[rows, col]  # noqa: E731
    Rr, tr = refine_stereo_motion(R0, t0, np.column_stack((g(xy, c), g(disp, c))),
                                  np.column_stack((g(xy, -1), g(disp, -1))), g(sd, c), g(sd, -1), GEOM, 0.5,
                                  cov0=g(cov, c), cov1=g(cov, -1))
    assert np.array_equal(R, Rr) and np.array_equal(t, tr)
    if max_points >= 150:  # enough points: the refit finds the camera motion
        assert np.linalg.norm(t - s["t"]) < 0.05


def test_homography_misses_the_walker(scene):
    """The paper's homography model: the car is an outlier, but the walker at the wearer's pace moves
    in the image almost like the background and is mostly taken for background."""
    s = scene
    r = fit_homography(s["o0"][:, :2], s["o1"][:, :2], 1.0, 320 * 240, np.random.default_rng(0))
    walker = s["label"] == 2
    car = s["label"] == 1
    assert (~r.inliers[car]).mean() > 0.9
    assert (~r.inliers[walker]).mean() < 0.5


def test_residuals_normalised_by_depth_uncertainty(scene):
    """Static residual components are ~unit Gaussian at every depth (σ_Z ∝ Z²): near and far alike."""
    s = scene
    static = s["label"] == 0
    n = static.sum()
    sd = np.full(n, SIGMA_D)
    comps, _, dof = stereo_residuals(s["R"], s["t"], s["o0"][static], s["o1"][static], sd, sd, GEOM,
                                     SIGMA_PX / np.sqrt(2))
    assert np.all(dof == 3)
    z = GEOM.fB / s["o0"][static, 2]
    for band in (z < 8, z >= 8):
        std = comps[band].std(axis=0)
        assert np.all(std > 0.8) and np.all(std < 1.2), std


def test_transform_helpers():
    R = rotation(0.1, 0.2, -0.3)
    T = to_matrix(R, np.array([1.0, 2, 3]))
    np.testing.assert_allclose(invert(T) @ T, np.eye(4), atol=1e-12)


def test_too_few_points():
    with pytest.raises(ValueError, match=">= 3"):
        fit_stereo_motion(np.ones((2, 3)), np.ones((2, 3)), np.ones(2), np.ones(2), GEOM, 0.5,
                          np.random.default_rng(0))


def test_nearest_rotation_and_rigid_project_onto_the_rotations():
    from casnav.motion.egomotion import nearest_rotation, rigid

    rng = np.random.default_rng(5)
    R = cv2.Rodrigues(np.array([0.1, -0.2, 0.3]))[0]
    noisy = R + rng.normal(0, 1e-4, (3, 3))
    Q = nearest_rotation(noisy)
    assert np.abs(Q @ Q.T - np.eye(3)).max() < 1e-12 and np.linalg.det(Q) > 0
    assert np.abs(Q - R).max() < 1e-3
    assert np.linalg.det(nearest_rotation(np.diag([1.0, 1.0, -1.0]))) > 0  # never a reflection
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = 1.01 * R, (1.0, 2.0, 3.0)
    Tr = rigid(T)
    assert np.abs(Tr[:3, :3] - R).max() < 1e-12 and (Tr[:3, 3] == T[:3, 3]).all() and (Tr[3] == T[3]).all()
    assert np.isnan(rigid(np.full((4, 4), np.nan))).all()
