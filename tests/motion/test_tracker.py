"""The motion stage end to end on tiny image sequences with exact depth."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from casnav.motion.params import MotionParams
from casnav.motion.tracker import MotionTracker
from casnav.types import MotionEstimate
from tests.motion.scenes import H, RIG, W, two_planes_and_a_mover

FRAMES = 14
MOVER_PX = 1.5      # image speed of the mover, px/frame
CAM_TX = 0.02       # camera translation, m/frame


def run(model: str, seed: int = 0):
    mt = MotionTracker(RIG, MotionParams(model=model, max_tracks=300), seed=3)
    out = []
    for k, (gray, depth, mask) in enumerate(two_planes_and_a_mover(seed, FRAMES, MOVER_PX, CAM_TX)):
        mt.track(gray, k / 15)
        out.append((mt.classify(depth), mask))
    return mt, out


@pytest.fixture(scope="module", params=["stereo6dof", "homography"])
def result(request):
    return request.param, run(request.param)


def labels(est: MotionEstimate, mask: np.ndarray, margin_px: int, swept: np.ndarray | None = None):
    """on: points on the mover; near: within margin_px of where the mover is or was (``swept``)."""
    xi = np.clip(np.rint(est.points_px).astype(int), 0, [W - 1, H - 1])
    on = mask[xi[:, 1], xi[:, 0]]
    region = mask if swept is None else swept
    near = cv2.dilate(region.astype(np.uint8), np.ones((2 * margin_px + 1,) * 2, np.uint8))[xi[:, 1], xi[:, 0]] > 0
    return on, near


def test_finds_the_mover_and_nothing_else(result):
    model, (_, out) = result
    window = MotionParams().window_frames
    for k, (est, mask) in enumerate(out):
        margin = MotionParams().lk_window_px  # KLT windows that overlapped the mover's outline while tracked
        swept = np.any([m for _, m in out[max(0, k - window + 1):k + 1]], axis=0)  # mover within the window
        on, near = labels(est, mask, margin, swept)
        # points whose KLT window spans the junction of the two planes are not world points
        junction = np.abs(est.points_px[:, 1] - H / 2) < margin
        # static points away from the mover's path and the junction are never raised by the stereo
        # model; the homography cannot model the two planes' parallax, so allows a few
        static = ~near & ~junction
        allowed = 0 if model == "stereo6dof" else int(0.05 * static.sum())
        assert (est.moving & static).sum() <= allowed, (model, k)
        if k >= 6:
            assert est.moving[on].mean() > 0.6, (model, k)
    assert np.mean([est.moving[labels(est, mask, 0)[0]].mean() for est, mask in out[6:]]) > 0.7


def test_output_contract(result):
    _, (mt, out) = result
    est = out[-1][0]
    n = len(est.track_ids)
    assert est.points_px.shape == (n, 2) and est.points_px.dtype == np.float32
    assert est.depth_m.shape == est.residual.shape == est.moving_prob.shape == est.moving.shape == (n,)
    assert np.all((est.moving_prob >= 0) & (est.moving_prob <= 1))
    np.testing.assert_allclose(np.nanmedian(est.depth_m[est.points_px[:, 1] < H / 2 - 3]), 8.0, rtol=1e-3)
    assert est.ego_R.shape == (3, 3) and est.ego_t_m.shape == (3,)
    assert out[0][0].ego_R is None  # no motion before the second frame


def test_track_history_is_ground_relative():
    mt, out = run("stereo6dof")
    est, mask = out[-1]
    hist = mt.track_history(est.track_ids)
    W_ = mt.params.window_frames
    assert hist.points_m.shape == (len(est.track_ids), W_, 3)
    full = np.all(np.isfinite(hist.points_m[:, :, 0]), axis=1)
    on, near = labels(est, mask, 7)
    static = full & ~near
    # a static point stays put in the current camera frame (to depth-noise-free precision)
    drift = np.linalg.norm(hist.points_m[static, -1] - hist.points_m[static, 0], axis=1)
    assert np.median(drift) < 0.02
    # the mover's ground-relative displacement: its image speed at 3 m plus the camera's speed
    mover = full & on
    assert mover.sum() >= 3
    dx = np.median(hist.points_m[mover, -1, 0] - hist.points_m[mover, 0, 0])
    want = (MOVER_PX * 3.0 / RIG.f_px + CAM_TX) * (W_ - 1)
    assert abs(dx - want) < 0.25 * want
    unknown = mt.track_history(np.array([10 ** 9]))
    assert np.all(np.isnan(unknown.points_m))


def test_deterministic_and_reset():
    _, a = run("stereo6dof")
    _, b = run("stereo6dof")
    np.testing.assert_array_equal(a[-1][0].moving, b[-1][0].moving)
    np.testing.assert_array_equal(a[-1][0].residual, b[-1][0].residual)
    mt, _ = run("stereo6dof")
    mt.reset()
    assert len(mt.window) == 0


def test_params_are_checked():
    with pytest.raises(ValueError, match="model"):
        MotionParams(model="affine")
    with pytest.raises(ValueError, match="window"):
        MotionParams(window_frames=1)
    with pytest.raises(ValueError, match="either_side_max_window_mrad"):
        MotionParams(either_side_max_window_mrad=-1.0)
    with pytest.raises(ValueError, match="analysis_fps"):
        MotionParams(analysis_fps=-15.0)


def test_either_side_judgement_follows_the_rigs_angular_resolution():
    from casnav.motion.tracker import either_side_judgement
    from casnav.rig import Rig

    p = MotionParams()  # LK window 9 px, limit 30 mrad
    assert not either_side_judgement(p, 220.0)  # 41 mrad: the 320x240 sim rig
    assert either_side_judgement(p, 440.0)  # 20 mrad: the OAK-D at 640x400
    assert either_side_judgement(MotionParams(edge_either_side=True), 220.0)
    assert not either_side_judgement(MotionParams(either_side_max_window_mrad=0.0), 440.0)
    assert either_side_judgement(p, 1000.0 * 9 / 29.9) and not either_side_judgement(p, 1000.0 * 9 / 30.1)
    oak = Rig.from_rectified(f_px=440.0, cx=320.0, cy=200.0, baseline_m=0.075, width=640, height=400)
    assert MotionTracker(oak).either_side and not MotionTracker(RIG).either_side


def test_far_points_are_judged_over_the_whole_window_near_ones_over_their_last_frames():
    from casnav.motion.tracker import reference_columns

    p = MotionParams(window_frames=10, near_window_frames=6, far_disparity_px=1.1, min_track_frames=2)
    usable = np.zeros((6, 9), bool)
    usable[0, :] = True   # far, tracked over the whole window
    usable[1, :] = True   # near, the same
    usable[2, :] = True   # no depth now: counted as near (nothing says it is far)
    usable[3, 6:] = True  # far, young: its own oldest frame
    usable[4, 8] = True   # far, seen once before: spans 2 frames, judged
    usable[5, 2] = True   # near, usable only before its last 6 frames: not judged
    disparity = np.array([0.8, 5.0, np.nan, 0.5, 1.0, 3.0])
    assert reference_columns(usable, disparity, p).tolist() == [0, 4, 4, 6, 8, -1]
    # the boundary: below far_disparity_px is far
    assert reference_columns(usable[:2], np.array([1.1, 1.0999]), p).tolist() == [4, 0]
    # off: the oldest usable frame for all
    off = MotionParams(window_frames=10, near_window_frames=0)
    assert reference_columns(usable, disparity, off).tolist() == [0, 0, 0, 6, 8, 2]
    # too short a span is not judged
    assert reference_columns(usable[4:5], disparity[4:5], MotionParams(min_track_frames=3)).tolist() == [-1]


def test_a_track_born_on_a_depth_edge_is_judged_from_its_oldest_frame_off_it():
    from casnav.motion.tracker import reference_columns

    p = MotionParams(window_frames=10, near_window_frames=0, min_track_frames=2, clean_reference_min_frames=4)
    usable = np.ones((4, 9), bool)
    on_edge = np.zeros((4, 9), bool)
    on_edge[0, :3] = True   # on an edge in its first three frames: judged from the fourth (spans 7 frames)
    on_edge[1, :7] = True   # off the edge only in its last two frames before now: too short, the oldest frame
    on_edge[2, :] = True    # always on an edge: the oldest frame (judged across the contour)
    on_edge[3, 1:] = True   # off the edge at its oldest frame: that one
    disparity = np.full(4, 0.5)
    assert reference_columns(usable, disparity, p, on_edge).tolist() == [3, 0, 0, 0]
    # the boundary of the span: column 6 spans frames 6..9, four frames
    on_edge[1, 6] = False
    assert reference_columns(usable, disparity, p, on_edge).tolist()[1] == 6
    # a near track keeps to its near window: its clean frame must lie inside it
    near = MotionParams(window_frames=10, near_window_frames=6, far_disparity_px=1.1, clean_reference_min_frames=4)
    on_edge[:] = False
    on_edge[0, 4:] = True  # off the edge only before its near window
    assert reference_columns(usable[:1], np.array([5.0]), near, on_edge[:1]).tolist() == [4]
    # off, or without the edge flags: the oldest usable frame
    assert reference_columns(usable, disparity, MotionParams(window_frames=10, near_window_frames=0,
                                                             clean_reference=False), on_edge).tolist() == [0, 0, 0, 0]
    assert reference_columns(usable, disparity, p).tolist() == [0, 0, 0, 0]
    # a window shorter than the span asked for: never a clean frame instead
    short = MotionParams(window_frames=4, near_window_frames=0, clean_reference_min_frames=6)
    edge3 = np.array([[True, False, False]])
    assert reference_columns(np.ones((1, 3), bool), np.array([0.5]), short, edge3).tolist() == [0]


def test_columns_only_far_tracks_use_take_the_chained_motion_without_a_refit(monkeypatch):
    import casnav.motion.tracker as T

    refits, refs = [], []
    real_refined, real_refs = T.MotionTracker._refined, T.reference_columns
    monkeypatch.setattr(T.MotionTracker, "_refined", lambda self, c, g: refits.append(c) or real_refined(self, c, g))
    monkeypatch.setattr(T, "reference_columns", lambda *a: refs.append(real_refs(*a)) or refs[-1])
    p = MotionParams(max_tracks=300, window_frames=10, near_window_frames=6, far_disparity_px=1e9)  # all far
    mt = MotionTracker(RIG, p, seed=3)
    for k, (gray, depth, _) in enumerate(two_planes_and_a_mover(0, FRAMES, MOVER_PX, CAM_TX)):
        mt.track(gray, k / 15)
        mt.classify(depth)
    judged_from = np.concatenate(refs)
    assert (judged_from[judged_from >= 0] < 4).sum() > 100  # far tracks judged over more than 6 frames
    assert refits and min(refits) >= 4  # ... from the chained motion: refits only where near tracks look


def test_the_homography_model_keeps_to_the_near_window(monkeypatch):
    columns = []
    real = MotionTracker._hom_cov
    monkeypatch.setattr(MotionTracker, "_hom_cov", lambda self, sel, c0: columns.append(c0) or real(self, sel, c0))
    mt = MotionTracker(RIG, MotionParams(model="homography", max_tracks=300, window_frames=10, near_window_frames=6), seed=3)
    for k, (gray, depth, _) in enumerate(two_planes_and_a_mover(0, FRAMES, MOVER_PX, CAM_TX)):
        mt.track(gray, k / 15)
        mt.classify(depth)
    assert columns and min(columns) == 4  # fitted and judged from the last 6 frames only
    columns.clear()
    mt = MotionTracker(RIG, MotionParams(model="homography", max_tracks=300, window_frames=10, near_window_frames=0), seed=3)
    for k, (gray, depth, _) in enumerate(two_planes_and_a_mover(0, FRAMES, MOVER_PX, CAM_TX)):
        mt.track(gray, k / 15)
        mt.classify(depth)
    assert min(columns) == 0


def test_depth_map_of_the_wrong_size_is_a_clear_error():
    from casnav.errors import CasnavError
    from tests.motion.scenes import depth_map

    mt = MotionTracker(RIG)
    gray, _, _ = next(two_planes_and_a_mover(0, 1))
    mt.track(gray, 0.0)
    with pytest.raises(CasnavError, match="calibration is for 160x120"):
        mt.classify(depth_map(np.ones((60, 80), np.float32)))


@pytest.mark.parametrize("field,value", [
    ("lk_window_px", 2), ("lk_levels", -1), ("lk_max_iterations", 0), ("lk_epsilon_px", 0.0),
    ("fb_max_error_px", 0.0), ("max_tracks", -1), ("sigma_track_px", 0.0), ("sigma_disparity_px", 0.0),
    ("min_points", 3), ("max_samples", 0), ("em_iterations", 0), ("min_depth_m", 0.0),
    ("moving_sigma_ratio", 1.0), ("min_track_frames", 0), ("texture_window_px", 0), ("refine_max_change_m", 0.0),
    ("near_window_frames", 1), ("far_disparity_px", -0.5), ("thin_edge_interval_steps", -1),
    ("thin_edge_fattening_px", -1), ("ambiguity_inlier_px", 0.0), ("ambiguity_fit_points", 7),
    ("ambiguity_min_px", 0.0), ("ambiguity_difference_ratio", 0.0),
])
def test_motion_params_refuse_unusable_values_by_name(field, value):
    with pytest.raises(ValueError, match=f"MotionParams.{field} must be"):
        MotionParams(**{field: value})


def test_poses_stay_rigid_over_a_long_stream_with_cuts_and_dropped_frames():
    """A clip looped with frames skipped (a scene cut at every loop, uneven steps): the poses
    chained from fit to fit keep rotations within rounding of orthonormal and stay finite. With
    rotations inverted by transposing, their rounding error used to be amplified round after
    round until they overflowed (singular values 46 after ~200 frames of such a stream)."""
    frames = [(g, d) for g, d, _ in two_planes_and_a_mover(4, 14, MOVER_PX, CAM_TX)]
    mt = MotionTracker(RIG, MotionParams(max_tracks=200), seed=0)
    rng = np.random.default_rng(0)
    k, t_s, worst = 0, 0.0, 0.0
    for _ in range(400):
        k = (k + int(rng.integers(1, 5))) % len(frames)
        t_s += float(rng.integers(1, 5)) / 15
        gray, depth = frames[k]
        mt.track(gray, t_s)
        mt.classify(depth)
        pose = mt.window.pose[-1]
        if np.isfinite(pose).all():
            R = pose[:3, :3]
            worst = max(worst, float(np.abs(R @ R.T - np.eye(3)).max()))
            assert np.abs(pose[:3, 3]).max() < 1e3
    assert worst < 1e-9


def test_relaxed_forward_backward_check_follows_the_rigs_angular_resolution():
    from casnav.motion.tracker import relaxed_fb_check
    from casnav.rig import Rig

    p = MotionParams()  # LK window 9 px, from 30 mrad
    assert relaxed_fb_check(p, 220.0)  # 41 mrad: the 320x240 sim rig
    assert not relaxed_fb_check(p, 440.0)  # 20 mrad: the OAK-D at 640x400
    assert relaxed_fb_check(MotionParams(fb_moving_min_window_mrad=0.0), 440.0)
    assert not relaxed_fb_check(MotionParams(fb_moving_max_error_px=0.5), 220.0)  # = the ordinary limit: off
    assert relaxed_fb_check(p, 1000.0 * 9 / 30.1) and not relaxed_fb_check(p, 1000.0 * 9 / 29.9)
    oak = Rig.from_rectified(f_px=440.0, cx=320.0, cy=200.0, baseline_m=0.075, width=640, height=400)
    assert MotionTracker(RIG).relax_fb and not MotionTracker(oak).relax_fb
    with pytest.raises(ValueError, match="fb_moving_max_error_px"):
        MotionParams(fb_moving_max_error_px=0.4)
    with pytest.raises(ValueError, match="fb_moving_prob"):
        MotionParams(fb_moving_prob=1.5)
    with pytest.raises(ValueError, match="slide_sigmas"):
        MotionParams(slide_sigmas=-1.0)


def test_slid_tracks_are_the_relaxed_ones_whose_depth_jumped():
    from casnav.motion.tracker import slid_tracks

    relaxed = np.array([True, True, True, True, False])
    prev = np.array([2.0, 2.0, np.nan, 2.0, 2.0])
    now = np.array([2.1, 3.5, 2.0, np.nan, 9.0])
    s = np.full(5, 0.2)
    # 0.1 px is within 3 sigmas of 0.28 px; 1.5 px is not; unknown depth cannot show continuity;
    # a track the ordinary limit passed is never tested
    np.testing.assert_array_equal(slid_tracks(relaxed, prev, s, now, s, 3.0), [False, True, True, True, False])
    assert not slid_tracks(relaxed, prev, s, now, s, 0.0).any()  # 0 = off
    assert slid_tracks(relaxed, prev, s, now, s, 5.0)[1] and not slid_tracks(relaxed, prev, s, now, s, 6.0)[1]


def test_tracker_drops_relaxed_tracks_that_slid_and_flags_the_moving_for_the_next_check():
    p = MotionParams(max_tracks=300)
    mt = MotionTracker(RIG, p, seed=3)
    frames = list(two_planes_and_a_mover(0, 8, MOVER_PX, CAM_TX))
    for k, (gray, depth, _) in enumerate(frames[:-1]):
        mt.track(gray, k / 15)
        est = mt.classify(depth)
    assert mt.relax_fb  # the 160x120 test rig: a 9 px window spans 82 mrad
    np.testing.assert_array_equal(np.sort(mt.klt._moving_ids), np.sort(est.track_ids[est.moving_prob >= p.fb_moving_prob]))
    gray, depth, _ = frames[-1]
    mt.track(gray, 7 / 15)
    win = mt.window
    old = np.flatnonzero(np.isfinite(win.disparity_px[:, -2]))[:2]
    assert old.size == 2
    ids = win.ids[old].copy()
    mt.klt.relaxed_ids = ids  # as if both passed the check only by the relaxed limit ...
    win.disparity_px[old[0], -2] += 2.0  # ... and the first was on a surface 2 px nearer a frame ago
    n = len(win)
    est = mt.classify(depth)
    assert ids[0] not in est.track_ids and ids[1] in est.track_ids
    assert len(est.track_ids) == n - 1 and est.points_px.shape == (n - 1, 2)
