"""How depth-edge tracks are judged (casnav.motion.edge_points and the tracker's use of it)."""

from __future__ import annotations

import numpy as np
import pytest

from casnav.motion.edge_points import implied_reference_disparity, left_edge_tracks, own_depth_alternative
from casnav.motion.params import MotionParams
from casnav.motion.tracker import MotionTracker
from tests.motion.scenes import FB, RIG

F, CX, CY = RIG.f_px, RIG.cx, RIG.cy


def test_own_depth_alternative_takes_edge_points_by_the_rule_of_the_rig():
    # tracks: on an edge at the reference only / now only / at both / at neither / unjudged
    ref = np.array([0, 0, 1, 1, -1])
    on_edge = np.array([[1, 0, 0], [0, 0, 1], [0, 1, 1], [0, 0, 0], [1, 1, 0]], bool)
    assert own_depth_alternative(ref, on_edge, False, False).tolist() == [False] * 5
    # a point that left the edge is a surface point beside it; a T-junction stays on the contour
    assert own_depth_alternative(ref, on_edge, False, True).tolist() == [True, False, False, False, False]
    assert own_depth_alternative(ref, on_edge, True, False).tolist() == [True, True, True, False, False]
    assert own_depth_alternative(ref, on_edge, True, True).tolist() == [True, True, True, False, False]
    assert own_depth_alternative(np.zeros(0, np.int64), np.zeros((0, 3), bool), True, True).shape == (0,)


def test_left_edge_tracks_need_a_current_disparity():
    ref = np.array([0, 0, 0, -1])
    on_edge = np.array([[1, 0], [1, 0], [1, 1], [1, 0]], bool)
    d_now = np.array([5.0, np.nan, 5.0, 5.0])
    assert left_edge_tracks(ref, on_edge, d_now).tolist() == [True, False, False, False]
    assert left_edge_tracks(np.zeros(0, np.int64), np.zeros((0, 2), bool), np.zeros(0)).shape == (0,)


def _motion(rng) -> np.ndarray:
    w = rng.normal(0, 0.05, 3)
    th = np.linalg.norm(w)
    k = w / th
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + np.sin(th) * Kx + (1 - np.cos(th)) * Kx @ Kx
    T[:3, 3] = rng.normal(0, 0.1, 3)
    return T


def _project(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.column_stack((F * X[:, 0] / X[:, 2] + CX, F * X[:, 1] / X[:, 2] + CY)), FB / X[:, 2]


def test_implied_reference_disparity_inverts_the_motion_of_a_static_point():
    rng = np.random.default_rng(0)
    n = 50
    X_ref = np.column_stack((rng.uniform(-2, 2, n), rng.uniform(-1, 1, n), rng.uniform(2, 20, n)))
    T = np.stack([_motion(rng) for _ in range(n)])
    X_now = np.einsum("nij,nj->ni", T[:, :3, :3], X_ref) + T[:, :3, 3]
    xy_now, d_now = _project(X_now)
    got = implied_reference_disparity(xy_now, d_now, T, F, CX, CY, FB)
    np.testing.assert_allclose(got, FB / X_ref[:, 2], rtol=1e-10)


def test_implied_reference_disparity_is_nan_without_depth_or_motion_or_behind_the_camera():
    T = np.tile(np.eye(4), (4, 1, 1))
    T[1] = np.nan
    T[3, 2, 3] = 3.0  # X_ref = X_now - t: a point 2 m away now lay 1 m behind the reference camera
    xy = np.full((4, 2), 80.0)
    d = np.array([np.nan, FB / 2, FB / 2, FB / 2])
    got = implied_reference_disparity(xy, d, T, F, CX, CY, FB)
    assert np.isnan(got[0]) and np.isnan(got[1]) and np.isnan(got[3])
    assert got[2] == pytest.approx(FB / 2)


def _crafted_tracker(params: MotionParams, cases: dict) -> tuple[MotionTracker, np.ndarray]:
    """A tracker whose 4-frame window holds one track per case, judged from column 0 under a
    known camera motion (the wearer walks 0.3 m forward): name -> (X_ref (3,) m, X_now (3,) m,
    the reference's disparity error px, near-side disparity at the reference px)."""
    mt = MotionTracker(RIG, params)
    win = mt.window
    T = np.eye(4)
    T[2, 3] = -0.3  # X_now = X_ref - (0, 0, 0.3): static points come closer
    n = len(cases)
    win.add(np.arange(1, n + 1), np.zeros((n, 2), np.float32))
    for i, (X_ref, X_now, err_px, near_px) in enumerate(cases.values()):
        xy0, d0 = _project(np.array([X_ref]))
        xy1, d1 = _project(np.array([X_now]))
        win.xy[i, 0], win.xy[i, -1] = xy0[0], xy1[0]
        win.disparity_px[i, 0], win.disparity_px[i, -1] = d0[0] + err_px, d1[0]
        win.near_disparity_px[i, 0] = near_px
        win.edge_normal[i, 0] = (1.0, 0.0)  # a vertical post to the point's right
        win.on_edge[i, 0] = True
    win.sigma_disparity_px[:, [0, -1]] = 0.15
    win.cov_px2[:, [0, -1]] = (0.25, 0.0, 0.25)
    mt._cur_from[0] = T  # the motion from column 0 to now, as a fit would have left it
    return mt, np.zeros(n, np.int64)


CASES = {
    # a static point beside a nearer post, its reference disparity fattened by 1.5 px, 30 % of
    # the 5 px step (as measured at a bin beside a bollard on the 640x400 sim rig)
    "static": (np.array([1.2, 0.2, 3.0]), np.array([1.2, 0.2, 2.7]), 1.5, 2.75 + 5.0),
    # a person walking across: 0.25 m sideways beside the wearer's motion
    "crossing": (np.array([1.2, 0.2, 3.0]), np.array([1.45, 0.2, 2.7]), 0.0, 2.75 + 0.4),
    # a person ahead at the wearer's pace: keeps its place and depth (the reference clean)
    "same_pace": (np.array([1.2, 0.2, 3.0]), np.array([1.2, 0.2, 3.0]), 0.0, 2.75 + 0.4),
}


def test_points_that_left_an_edge_are_judged_by_their_current_depth():
    def judged(**kw):
        mt, ref = _crafted_tracker(MotionParams(edge_either_side=False, either_side_max_window_mrad=0.0, **kw), CASES)
        r2, dof = mt._residuals_from(ref)
        return dict(zip(CASES, r2 / dof))

    without = judged(left_edge_current_depth=False)
    with_ = judged(left_edge_current_depth=True)
    # the fattened reference made the static point look like a mover; its current depth does not
    assert without["static"] > 2.5 and with_["static"] < 0.5, (without, with_)
    # movers stay movers: across the view, and keeping its place and depth (the paper's Figure 7
    # case: off the image centre, a static point would have moved outwards)
    assert with_["crossing"] > 9.0 and with_["same_pace"] > 9.0, with_


def _blended_contour_tracker(params: MotionParams, thin: bool) -> tuple[MotionTracker, np.ndarray, list]:
    """Contour tracks beside a post 3 m away, each KLT window half on the post and half on what
    lies behind along the same ray, judged from column 0 while the wearer walks 0.5 m forward and
    turns 0.03 rad: LK's shift of such a window is the mean of the two surfaces' image motions.
    Cases: a far wall (12 m, static), and a cyclist crossing behind the post (5 m, 0.8 m
    to the right). ``thin``: the post is thinner than the LK window (the far side's disparity known)."""
    th = 0.03
    T = np.eye(4)
    T[:3, :3] = [[np.cos(th), 0, np.sin(th)], [0, 1, 0], [-np.sin(th), 0, np.cos(th)]]
    T[2, 3] = -0.5
    ray = np.array([0.4, 0.067, 1.0])
    post = 3.0 * ray
    behind = {"static wall": (12.0 * ray, np.zeros(3)), "crossing cyclist": (5.0 * ray, np.array([0.8, 0, 0]))}
    mt = MotionTracker(RIG, params)
    win = mt.window
    n = len(behind)
    win.add(np.arange(1, n + 1), np.zeros((n, 2), np.float32))
    move = lambda X: T[:3, :3] @ X + T[:3, 3]
    xy0, d_post0 = _project(post[None])
    xy_post1, d_post1 = _project(move(post)[None])
    for i, (X, dX) in enumerate(behind.values()):
        xy_far1, _ = _project((move(X) + dX)[None])
        win.xy[i, 0], win.xy[i, -1] = xy0[0], 0.5 * (xy_post1[0] + xy_far1[0])
        win.disparity_px[i, 0] = win.disparity_px[i, -1] = np.nan  # the map is invalid on the edge
        win.near_disparity_px[i, 0], win.near_disparity_px[i, -1] = d_post0[0], d_post1[0]
        win.far_disparity_px[i, 0] = _project(X[None])[1][0] if thin else np.nan
        win.edge_normal[i, [0, -1]] = (1.0, 0.0)  # the post to the point's right
        win.on_edge[i, [0, -1]] = True
    win.sigma_disparity_px[:, [0, -1]] = 0.15
    win.cov_px2[:, [0, -1]] = (0.25, 0.0, 0.25)
    mt._cur_from[0] = T
    return mt, np.zeros(n, np.int64), list(behind)


@pytest.mark.parametrize("steps", [0, 5])
def test_a_window_mixing_a_thin_post_with_the_far_side_is_judged_by_a_disparity_between_the_two(steps):
    def judged(thin):
        mt, ref, names = _blended_contour_tracker(MotionParams(thin_edge_interval_steps=steps,
                                                               either_side_max_window_mrad=0.0), thin)
        r2, dof = mt._residuals_from(ref)
        return dict(zip(names, r2 / dof))

    wide, thin = judged(False), judged(True)
    # judged by the post's disparity alone, the blend of the post's and the wall's motion looks
    # like a mover (2.3 sigma); beside a thin post (the far side known), with the interval, not
    assert wide["static wall"] > 5.0, wide
    if steps:
        assert thin["static wall"] < 0.1, thin
    else:
        assert thin == wide
    # a mover whose motion no static point's between the two depths explains stays a mover
    assert thin["crossing cyclist"] == wide["crossing cyclist"] > 16.0, (thin, wide)
