"""The objects stage on rendered sim clips.

1. With an *oracle* motion stage (corner points flagged moving from the GT ids, plus 1 % random
   false flags, exact ego-motion from the GT poses, GT depth): pins what the objects stage itself
   achieves on realistic geometry (articulated people, oblique cars, ground, head motion).
2. With the real ``MotionTracker`` (and GT depth): the whole sparse chain finds the person walking
   ahead in the wearer's direction (the paper's Figure 7 case) at the right depth.
"""

import functools

import cv2
import numpy as np
import pytest

from casnav.evaluate.object_metrics import FrameRecord, score_objects
from casnav.objects.stage import ObjectTracker
from casnav.types import DepthMap, MotionEstimate

sim_render = pytest.importorskip("casnav.sim.render")

FALSE_FLAG_RATE = 0.01
CORNERS = 500


def gt_depth_map(rig, sim_frame) -> DepthMap:
    z = np.where(np.isfinite(sim_frame.left.depth_m), sim_frame.left.depth_m, np.nan).astype(np.float32)
    d = (rig.f_px * rig.baseline_m / z).astype(np.float32)
    sigma = (z ** 2 * 0.1 / (rig.f_px * rig.baseline_m)).astype(np.float32)
    return DepthMap(d, z, sigma, np.isfinite(z).astype(np.float32))


ORACLE_IDS_PER_FRAME = 1_000_000  # track-id block of one frame's fresh corners


def oracle_motion(sim_frame, prev_pose, depth: DepthMap, rng) -> MotionEstimate:
    fr = sim_frame.frame
    pts = cv2.goodFeaturesToTrack(fr.left, CORNERS, 0.01, 5).reshape(-1, 2).astype(np.float32)
    ij = pts.astype(np.int64)
    moving = (fr.gt.moving_ids[ij[:, 1], ij[:, 0]] > 0) | (rng.random(len(pts)) < FALSE_FLAG_RATE)
    z = depth.depth_m[ij[:, 1], ij[:, 0]]
    R = t = None
    if prev_pose is not None:
        R = sim_frame.pose.R_cw @ prev_pose.R_cw.T
        t = sim_frame.pose.t_cw - R @ prev_pose.t_cw
    n = len(pts)
    # corners are detected afresh every frame: each is a new trajectory, so its id is never reused
    ids = fr.index * ORACLE_IDS_PER_FRAME + np.arange(n, dtype=np.int64)
    return MotionEstimate(pts, ids, z, np.zeros(n, np.float32), moving.astype(np.float32),
                          moving, R, t, "oracle")


def run_oracle(name, seed, seconds):
    clip = sim_render.render_scenario(name, seed=seed, seconds=seconds)
    tracker = ObjectTracker(clip.rig, seed=0)
    rng = np.random.default_rng(seed)
    records, prev = [], None
    for i in range(clip.n_frames):
        sf = clip.render(i)
        depth = gt_depth_map(clip.rig, sf)
        out = tracker.update(oracle_motion(sf, prev, depth, rng), depth, sf.frame.t_s)
        prev = sf.pose
        records.append(FrameRecord(i, sf.frame.t_s, sf.frame.gt.objects,
                                   tuple(o.to_json() for o in out.objects), out.nearest))
    scores, _ = score_objects(records, clip.n_frames / clip.fps)
    return scores


@pytest.fixture(scope="session")
def oracle_scores():
    return {name: run_oracle(name, seed=3, seconds=2.5)
            for name in ("walker_same_dir", "crossing", "car_approach", "static_walk")}


def test_oracle_motion_moving_scenarios(oracle_scores):
    total = oracle_scores["walker_same_dir"] + oracle_scores["crossing"] + oracle_scores["car_approach"]
    assert total.f1 >= 0.85, total.to_dict()
    assert total.precision >= 0.95, total.to_dict()
    assert total.median_depth_error_rel <= 0.05, total.to_dict()
    assert total.approach_accuracy >= 0.95, total.to_dict()
    assert total.nearest_hit_rate >= 0.8, total.to_dict()
    assert total.median_delay_s is None or total.median_delay_s <= 0.34, total.to_dict()


def test_oracle_motion_static_walk_raises_nothing(oracle_scores):
    s = oracle_scores["static_walk"]
    assert s.false_alarms == 0 and s.fp == 0, s.to_dict()


def test_real_motion_finds_the_walker_ahead():
    from casnav.motion.tracker import MotionTracker

    s = None
    for seed in (3, 4):  # two clips, pooled: the approaching flag of one walker at the wearer's pace sits near
        # its threshold in a few frames, and which ones moves with any change of the tracks (on seed 3
        # alone 0.94 -> 0.85 with tracks that moved by 0.0002 px, median, when LK became casnav's own)
        clip = sim_render.render_scenario("walker_same_dir", seed=seed, seconds=3.0)
        motion = MotionTracker(clip.rig, seed=0)
        tracker = ObjectTracker(clip.rig, seed=0)
        records = []
        for i in range(clip.n_frames):
            sf = clip.render(i)
            depth = gt_depth_map(clip.rig, sf)
            motion.track(sf.frame.left, sf.frame.t_s)
            out = tracker.update(motion.classify(depth), depth, sf.frame.t_s)
            records.append(FrameRecord(i, sf.frame.t_s, sf.frame.gt.objects,
                                       tuple(o.to_json() for o in out.objects), out.nearest))
        clip_scores, _ = score_objects(records, clip.n_frames / clip.fps)
        assert clip_scores.tp >= 5, (seed, clip_scores.to_dict())  # found in each, over several frames
        s = clip_scores if s is None else s + clip_scores
    assert s.median_depth_error_rel <= 0.05, s.to_dict()
    assert s.approach_scored == 0 or s.approach_accuracy >= 0.9, s.to_dict()  # walking ahead: not approaching


FPS = 15.0  # the clips' frame rate (render_scenario's default)
CACHED_SIZE = (320, 240)  # clips of this size that two chains share are rendered once


@functools.lru_cache(maxsize=2)
def _frames(name, seed, seconds):
    """(rig, StereoFrames) of a CACHED_SIZE clip, rendered once per session (the crossing's two
    chains, for one, read the same 60 frames)."""
    clip = sim_render.render_scenario(name, seed=seed, seconds=seconds, width=CACHED_SIZE[0], height=CACHED_SIZE[1])
    return clip.rig, tuple(f for f in clip.frames())


def run_full_chain(name, seed, seconds, size=(320, 240), first_hit=None, motion_params=None):
    """Dense depth (DepthEstimator) -> MotionTracker -> ObjectTracker on a rendered clip of
    ``size`` (width, height) px. ``first_hit``: a list that receives the ground-truth depth (m)
    of the first moving object matched by a reported box (IoU >= 0.3), if any.
    ``motion_params``: MotionParams of the motion stage (None = the defaults)."""
    from casnav.motion.params import MotionParams
    from casnav.motion.tracker import MotionTracker
    from casnav.objects.tracking import box_iou
    from casnav.stereo.depth import DepthEstimator

    if tuple(size) == CACHED_SIZE:
        rig, frames = _frames(name, seed, seconds)
    else:
        clip = sim_render.render_scenario(name, seed=seed, seconds=seconds, width=size[0], height=size[1])
        rig, frames = clip.rig, clip.frames()
    depth_stage = DepthEstimator(rig)
    motion = MotionTracker(rig, motion_params or MotionParams(), seed=0)
    tracker = ObjectTracker(rig, seed=0)
    records = []
    n_frames = 0
    try:
        for i, fr in enumerate(frames):
            n_frames += 1
            depth = depth_stage.compute(fr.left, fr.right)
            motion.track(fr.left, fr.t_s)
            out = tracker.update(motion.classify(depth), depth, fr.t_s)
            if first_hit is not None and not first_hit:
                first_hit += [g.depth_m for g in fr.gt.objects if g.moving
                              and any(box_iou(o.box, g.box) >= 0.3 for o in out.objects)][:1]
            records.append(FrameRecord(i, fr.t_s, fr.gt.objects, tuple(o.to_json() for o in out.objects),
                                       out.nearest))
    finally:
        depth_stage.close()
    return score_objects(records, n_frames / FPS)[0]


def test_full_chain_walker_ahead_found_and_standing_still_raises_nothing():
    walker = run_full_chain("walker_same_dir", seed=3, seconds=3.0)
    assert walker.tp >= 10, walker.to_dict()
    assert walker.median_depth_error_rel <= 0.07, walker.to_dict()
    stand = run_full_chain("static_stand", seed=3, seconds=3.0)
    assert stand.fp == 0 and stand.false_alarms == 0, stand.to_dict()


def test_oak_resolution_sees_the_approaching_car_farther_away():
    """At the OAK-D's native 640x400 the same code finds a car approaching from ~20 m several
    metres farther away than at 320x240 (twice the disparity per metre of depth, four times the
    pixels on the car). Seeds 3-6 gave first detections at 13.8-18.8 m against 9.1-13.3 m and
    recall 0.50-0.83 against 0.20-0.40; this pins seed 4 (18.2 m / 0.70 against 9.1 m / 0.20;
    with the prior box sized 1 disparity sigma nearer, session 18: 18.0 m / 0.79 against
    10.2 m / 0.28)."""
    near, far = [], []
    small = run_full_chain("car_approach", seed=4, seconds=4.0, size=(320, 240), first_hit=near)
    oak = run_full_chain("car_approach", seed=4, seconds=4.0, size=(640, 400), first_hit=far)
    assert far and far[0] >= 15.0, (far, oak.to_dict())
    assert not near or far[0] >= near[0] + 4.0, (near, far)
    assert oak.recall >= small.recall + 0.3, (small.to_dict(), oak.to_dict())
    # (its false positives: one track on the background just right of the car, at its depth
    # edge, 4-7 frames depending on the depth stage's exact maps; precision 0.86-0.92)
    assert oak.precision >= 0.85, oak.to_dict()


def test_moving_tracks_survive_a_looser_round_trip_so_a_crossing_person_is_found_sooner():
    """crossing seed 101 at 320x240: the person's few corners straddle its silhouette and fail
    the 0.5 px forward-backward check after 1-3 frames. With the 1.0 px limit for tracks flagged
    moving it was matched in 46 frames from 0.67 s after entering the warning range, against 32
    frames from 1.6 s with the strict check (41 frames from 1.0 s since points that left a depth
    edge are also judged by their current depth)."""
    from dataclasses import replace

    from casnav.motion.params import MotionParams

    loose = run_full_chain("crossing", seed=101, seconds=4.0)
    strict = run_full_chain("crossing", seed=101, seconds=4.0,
                            motion_params=replace(MotionParams(), fb_moving_max_error_px=0.5))
    assert loose.tp >= 40 and loose.tp >= strict.tp + 3, (loose.to_dict(), strict.to_dict())
    assert loose.median_delay_s <= 0.8 and loose.median_delay_s < strict.median_delay_s, (loose.to_dict(),
                                                                                          strict.to_dict())
    assert loose.fp <= 2, loose.to_dict()
