"""The motion stage on short sim clips: per-point precision/recall of ``moving`` against the GT
moving-object ids, both models, with GT disparity as the depth map (and once with the real depth
stage). Bounds are set below what was measured (see the module's report) so they pin behaviour
without being tuned to one seed's noise."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("casnav.sim")

from casnav.bench.motion import run_model, sim_frames  # noqa: E402
from casnav.motion.params import MotionParams  # noqa: E402

SEED = 3
SECONDS = 2.0
_CACHE: dict = {}


def scores(scenario: str, model: str) -> dict:
    if scenario not in _CACHE:
        _CACHE[scenario] = sim_frames(scenario, SEED, SECONDS)
    rig, frames = _CACHE[scenario]
    key = (scenario, model)
    if key not in _CACHE:
        # the GT disparity is exact: refining it against the images (off by default) could only add their noise
        params = MotionParams(model=model, refine_disparity=False)
        _CACHE[key] = run_model(rig, frames, params, with_objects=False)["scores"]
    return _CACHE[key]


def test_car_approach():
    s = scores("car_approach", "stereo6dof")
    # (precision 0.754 with a 6-frame window for all points, 0.687 since far points are judged
    # over 10: more of the far static points are flagged too; recall 0.660 either way)
    assert s["precision"] > 0.65 and s["recall"] > 0.5, s
    h = scores("car_approach", "homography")
    assert s["precision"] > h["precision"] + 0.2, (s, h)


def test_walker_same_direction_found_by_stereo_not_by_homography():
    """The paper's Figure 7 case: a person ahead at the wearer's pace keeps its depth."""
    s = scores("walker_same_dir", "stereo6dof")
    h = scores("walker_same_dir", "homography")
    assert s["recall"] > 0.25 and s["precision"] > 0.2, s
    assert s["recall"] > 3 * h["recall"], (s, h)


def test_crossing():
    s = scores("crossing", "stereo6dof")
    assert s["recall"] > 0.4, s
    assert s["static_flagged"] < 0.03, s


@pytest.mark.parametrize("scenario,bound", [("static_walk", 0.03), ("static_stand", 0.01)])
def test_static_scenes_raise_almost_nothing(scenario, bound):
    s = scores(scenario, "stereo6dof")
    assert s["tp"] == 0 and s["fn"] == 0  # no movers in the scene
    assert s["static_flagged"] < bound, s


def test_with_the_real_depth_stage():
    depth_mod = pytest.importorskip("casnav.stereo.depth")
    from casnav.motion.scoring import PointScores
    from casnav.motion.tracker import MotionTracker
    from casnav.sim import render_scenario

    clip = render_scenario("car_approach", seed=SEED, seconds=SECONDS)
    mt = MotionTracker(clip.rig, MotionParams())
    sc = PointScores()
    with depth_mod.DepthEstimator(clip.rig) as de:
        for f in clip.frames():
            # with the right image, as the pipeline runs it: the tracks' disparities refined against it
            mt.track(f.left if f.left.ndim == 2 else f.left[..., 0], f.t_s,
                     f.right if f.right.ndim == 2 else f.right[..., 0])
            sc.add(mt.classify(de.compute(f.left, f.right)), f.gt.moving_ids)
    assert sc.precision > 0.3 and sc.recall > 0.45, sc.as_dict()
    assert sc.false_positive_rate < 0.03, sc.as_dict()


def _real_depth_frames(scenario):
    depth_mod = pytest.importorskip("casnav.stereo.depth")
    from casnav.sim import render_scenario

    key = ("real_depth", scenario)
    if key not in _CACHE:
        clip = render_scenario(scenario, seed=SEED, seconds=SECONDS)
        with depth_mod.DepthEstimator(clip.rig) as de:
            _CACHE[key] = clip.rig, [(f.left if f.left.ndim == 2 else f.left[..., 0], f.t_s,
                                       de.compute(f.left, f.right), f.gt) for f in clip.frames()]
    return _CACHE[key]


def _static_points_flagged(scenario, params):
    from casnav.motion.scoring import PointScores
    from casnav.motion.tracker import MotionTracker

    rig, frames = _real_depth_frames(scenario)
    mt = MotionTracker(rig, params)
    sc = PointScores()
    for gray, t_s, depth, gt in frames:
        mt.track(gray, t_s)
        sc.add(mt.classify(depth), gt.moving_ids)
    return sc.fp


def test_contour_points_judged_without_the_near_side_disparity_on_real_depth():
    """At an occluding contour the near side inside a KLT window is no fixed world point (its
    stereo disparity jumps as the window slides along the outline): judging contour points by it
    flags static structure; across-contour image residuals alone do not (head turning, standing)."""
    nominal = dict(contour_spread_noise=False)  # near-side disparity sigma = the matcher's
    with_d = _static_points_flagged("static_stand", MotionParams(contour_disparity=True, **nominal))
    without = _static_points_flagged("static_stand", MotionParams(contour_disparity=False, **nominal))
    assert without < 0.5 * with_d, (without, with_d)


def test_contour_prediction_uses_the_near_sides_disparity_spread_on_real_depth():
    """Walking: a contour point's predicted flow depends on the near side's disparity, whose
    noise there is its spread over the window, not the matcher's sigma."""
    spread = _static_points_flagged("static_walk", MotionParams(contour_spread_noise=True))
    nominal = _static_points_flagged("static_walk", MotionParams(contour_spread_noise=False))
    assert spread < 0.8 * nominal, (spread, nominal)


def test_edge_points_judged_by_either_side_flag_fewer_static_points_on_real_depth():
    """``edge_either_side``: an edge point whose own depth explains its motion (a background
    point beside a near post or bin, tracked on the background) is not flagged. Walking past
    street furniture it flagged 0.35-0.55x the static points of the contour judgement alone
    (seeds 3, 4; 320x240 and 640x400)."""
    either = _static_points_flagged("static_walk", MotionParams(edge_either_side=True))
    contour = _static_points_flagged("static_walk", MotionParams(edge_either_side=False))
    assert either < 0.7 * contour, (either, contour)


def test_points_that_left_a_depth_edge_judged_by_their_own_depth_too_on_real_depth():
    """``left_edge_own_depth`` (320x240, where ``either_side`` is off): a point beside a depth
    edge at its reference frame but on none now is a surface point, not a T-junction of the
    contour, so the near side's depth must not be the only judge of its flow. Walking past
    street furniture it flagged 0.70x / 0.87x the static points (seeds 3 / 4, 320x240)."""
    p = dict(edge_either_side=False, either_side_max_window_mrad=0.0, left_edge_current_depth=False)
    left = _static_points_flagged("static_walk", MotionParams(left_edge_own_depth=True, **p))
    contour = _static_points_flagged("static_walk", MotionParams(left_edge_own_depth=False, **p))
    assert left < 0.85 * contour, (left, contour)


def _window_motion_errors(refine: bool, scenario: str = "walker_same_dir", seed: int = SEED,
                          seconds: float = SECONDS, window_frames: int = 6) -> np.ndarray:
    """(frames, W-1) |translation error| m of the motion from each window column to now against
    the sim's true head motion, with the real depth stage (window of ``window_frames``: the
    figures in the tests' docs were measured with 6)."""
    from casnav.motion.tracker import MotionTracker
    from casnav.pipeline.process import to_gray
    from casnav.sim import render_scenario
    from casnav.sim.scenarios import build_scenario
    from casnav.stereo.depth import DepthEstimator

    key = (scenario, seed, seconds, "clip")
    if key not in _CACHE:
        clip = render_scenario(scenario, seed=seed, width=320, height=240, seconds=seconds)
        depth = DepthEstimator(clip.rig)
        frames = [(to_gray(f.left), f.t_s, depth.compute(f.left, f.right)) for f in clip.frames()]
        _CACHE[key] = (clip.rig, frames, build_scenario(scenario, seed, seconds).head)
    rig, frames, head = _CACHE[key]
    tracker = MotionTracker(rig, MotionParams(refine_references=refine, window_frames=window_frames))
    errs, times = [], []
    for gray, t_s, depth_map in frames:
        times.append(t_s)
        tracker.track(gray, t_s)
        tracker.classify(depth_map)
        W = tracker.window.W
        if len(times) <= W:
            continue
        row = []
        for c in range(W - 1):
            T = tracker.cur_from(c)
            a, b = head.pose(times[-W + c]), head.pose(times[-1])
            R_true = b.R_cw @ a.R_wc
            row.append(np.linalg.norm(T[:3, 3] - (b.t_cw - R_true @ a.t_cw)))
        errs.append(row)
    return np.array(errs)


def test_every_window_frame_has_an_accurate_motion_to_now():
    """The motion from a younger window frame to now, chained through two frames' poses, was
    about twice as far off as the one fitted from the oldest frame; fitted directly it is not."""
    chained = np.median(_window_motion_errors(False), axis=0)
    direct = np.median(_window_motion_errors(True), axis=0)
    assert chained[0] == pytest.approx(direct[0])          # the oldest column's fit is the same
    assert chained[1:].max() > 1.5 * chained[0], chained   # the problem the refinement solves
    assert (direct[1:] <= 1.3 * direct[0] + 0.002).all(), direct
    assert direct.max() < 0.015, direct                     # m, over up to 5 frames of walking


def test_the_window_motions_do_not_drift_along_a_long_walk():
    """Composed through two frames' poses, the motion's error grew along the walk (the poses'
    chains of fits wander apart: 0.016-0.018 m in the first quarter of a 10-s walk, 0.040-0.043 m
    in the last; with session 31's tracks, which drop periodic-texture mislocks, 0.015-0.019 m
    and 0.025-0.044 m, the median of the younger columns 2.1 times as large); refitted, it stays
    at the oldest column's level."""
    def quarters(e):
        q = len(e) // 4
        return np.median(e[:q], axis=0), np.median(e[-q:], axis=0)

    first, last = quarters(_window_motion_errors(False, "static_walk", seconds=10.0))
    assert np.median(last[1:]) > 1.5 * np.median(first[1:]) and last.max() > 0.03, (first, last)
    first, last = quarters(_window_motion_errors(True, "static_walk", seconds=10.0))
    assert last.max() < 0.015 and last[1:].max() <= first.max() + 0.003, (first, last)


def test_the_default_long_window_keeps_every_motion_to_now_at_the_oldest_columns_level():
    """The same with the default window of 10 frames (up to 9 frames of walking; session 14:
    chained 0.014-0.023 m early and 0.06-0.10 m late in the 10-s walk, refitted 0.003-0.017 m)."""
    W = MotionParams().window_frames
    direct = np.median(_window_motion_errors(True, window_frames=W), axis=0)
    assert direct.shape == (W - 1,)
    assert (direct[1:] <= 1.3 * direct[0] + 0.002).all() and direct.max() < 0.02, direct
    chained = _window_motion_errors(False, "static_walk", seconds=10.0, window_frames=W)
    refitted = _window_motion_errors(True, "static_walk", seconds=10.0, window_frames=W)
    q = len(refitted) // 4
    late_chained, late = np.median(chained[-q:], axis=0), np.median(refitted[-q:], axis=0)
    assert late_chained[1:].min() > 2 * late[1:].max(), (late_chained, late)
    assert late.max() < 0.02 and late[1:].max() <= np.median(refitted[:q], axis=0).max() + 0.003, late
