from dataclasses import replace

import cv2
import pytest
import numpy as np

from casnav.objects.params import ObjectParams
from casnav.objects.stage import ObjectTracker
from casnav.objects.tracking import box_iou
from casnav.types import DepthMap
from tests.objects import synth

FPS = 15.0


def run(movers, n_frames, cam_speed=0.0, yaw_rate=0.0, rng=None, params=ObjectParams(), **kw):
    tracker = ObjectTracker(synth.rig(), params, seed=3)
    out = []
    for t, motion, depth, truth in synth.walk(movers, n_frames, FPS, cam_speed, yaw_rate, rng, **kw):
        out.append((t, tracker.update(motion, depth, t), truth, depth))
    return out


def test_legs_only_moving_gives_whole_person_mask(rng):
    person = synth.Mover(x_m=0.3, z_m=6.0, width_m=0.6, height_m=1.75, vx_mps=0.8,
                         moving_part=(0.6, 1.0), n_points=20)
    out = run([person], 5, rng=rng)
    t, frame, truth, depth = out[-1]
    assert len(frame.objects) == 1
    obj = frame.objects[0]
    x0, y0, x1, y1 = truth[0][2]
    person_px = np.zeros(frame.mask.shape, bool)
    person_px[y0:y1, x0:x1] = True
    got = frame.mask == obj.id
    recall = (got & person_px).sum() / person_px.sum()
    precision = (got & person_px).sum() / got.sum()
    assert recall > 0.95, recall          # the still torso and head are in the mask
    assert precision > 0.9, precision     # the ground at the feet is not
    assert box_iou(obj.box, truth[0][2]) > 0.85
    assert abs(obj.depth_m - 6.0) < 0.15


def test_without_ground_rejection_the_mask_leaks_into_the_ground(rng):
    person = synth.Mover(x_m=0.3, z_m=6.0, width_m=0.6, height_m=1.75, vx_mps=0.8, moving_part=(0.6, 1.0))
    params = ObjectParams(ground_rejection=False)
    t, frame, truth, _ = run([person], 5, rng=rng, params=params)[-1]
    x0, y0, x1, y1 = truth[0][2]
    got = frame.mask == frame.objects[0].id
    outside = got.sum() - got[y0:y1, x0:x1].sum()
    assert outside > 0.2 * (x1 - x0) * (y1 - y0)


def test_velocity_approaching_and_ttc_with_ego_motion(rng):
    # the wearer walks at 1.2 m/s turning the head at 0.1 rad/s; a cyclist comes at 3 m/s
    cyclist = synth.Mover(x_m=1.5, z_m=13.0, width_m=0.7, height_m=1.7, vx_mps=-0.5, vz_mps=-3.0)
    out = run([cyclist], 30, cam_speed=1.2, yaw_rate=0.1, rng=rng)
    errs, ttc_errs = [], []
    for t, frame, truth, _ in out[10:]:
        assert len(frame.objects) == 1
        o = frame.objects[0]
        assert frame.nearest == o.id
        c, v_gt, rect = truth[0]
        assert o.velocity_mps is not None
        errs.append(np.linalg.norm(np.array(o.velocity_mps) - v_gt))
        assert o.approaching
        centre = c - np.array([0, cyclist.height_m / 2, 0])
        cam_v = synth.rot_y(0.1 * t) @ np.array([0, 0, 1.2])
        rate = centre @ (v_gt - cam_v) / np.linalg.norm(centre)
        ttc_gt = np.linalg.norm(centre) / -rate
        ttc_errs.append(abs(o.ttc_s / ttc_gt - 1))
    assert np.median(errs) < 0.3, errs
    assert np.max(errs) < 0.8, errs
    assert np.median(ttc_errs) < 0.1, ttc_errs
    assert len({f.objects[0].id for _, f, _, _ in out[10:]}) == 1  # one identity throughout


def test_walking_ahead_at_wearer_pace_is_not_approaching(rng):
    # the paper's Figure 7 case: a person walks ahead in the same direction as the wearer
    ahead = synth.Mover(x_m=0.5, z_m=5.0, width_m=0.6, height_m=1.75, vz_mps=1.2)
    out = run([ahead], 25, cam_speed=1.2, rng=rng)
    for t, frame, truth, _ in out[8:]:
        o = frame.objects[0]
        assert not o.approaching and o.ttc_s is None
        assert abs(o.velocity_mps[2] - 1.2) < 0.3     # it moves relative to the ground
        assert abs(o.depth_m - truth[0][0][2]) < 0.2


def test_static_camera_object_receding_not_approaching(rng):
    walker = synth.Mover(x_m=-0.5, z_m=6.0, width_m=0.6, height_m=1.75, vz_mps=1.0)
    out = run([walker], 20, rng=rng)
    assert all(not f.objects[0].approaching for _, f, _, _ in out[8:])


def test_two_objects_keep_distinct_ids_and_rank_by_ttc(rng):
    near_slow = synth.Mover(x_m=-1.5, z_m=5.0, width_m=0.6, height_m=1.75, vx_mps=0.6)  # crossing, not closing
    far_fast = synth.Mover(x_m=2.0, z_m=14.0, width_m=1.8, height_m=1.5, vz_mps=-6.0)   # car coming
    out = run([near_slow, far_fast], 20, rng=rng)
    ids = set()
    for t, frame, truth, _ in out[6:]:
        assert len(frame.objects) == 2
        ids |= {o.id for o in frame.objects}
        first = frame.objects[0]
        assert first.approaching and first.position_m[0] > 1.0   # the car (right), by time to contact
        assert frame.nearest == first.id
        assert not frame.objects[1].approaching
    assert len(ids) == 2


def test_one_noisy_frame_and_noise_only_frames_raise_nothing(rng):
    # scattered false "moving" points every frame (none depth-consistent in one place)
    out = run([], 30, cam_speed=1.0, rng=rng, noise_moving=6)
    assert all(len(f.objects) == 0 and f.nearest is None and not f.mask.any() for _, f, _, _ in out)


def test_single_frame_blip_is_not_reported(rng):
    tracker = ObjectTracker(synth.rig(), ObjectParams(), seed=1)
    person = synth.Mover(x_m=0.0, z_m=6.0, width_m=0.6, height_m=1.75)
    for k in range(10):
        movers = [person] if k == 4 else []
        t, motion, depth, _ = next(synth.walk(movers, 1, FPS, 0.0, 0.0, rng))
        frame = tracker.update(motion, depth, k / FPS)
        assert frame.objects == ()


@pytest.mark.parametrize("residual,found", [(9.0, True), (3.0, False)])
def test_two_strong_tracks_on_a_crossing_person_are_enough(rng, residual, found):
    # a thin crossing person keeping two live tracks: found when both are far off the background
    # model (pair_min_residual_sigma), not when they are ordinary movers
    person = synth.Mover(x_m=-0.5, z_m=7.0, width_m=0.5, height_m=1.75, vx_mps=1.4, n_points=2)
    out = run([person], 8, rng=rng, moving_residual=residual)
    assert bool(out[-1][1].objects) == found
    if found:
        assert abs(out[-1][1].objects[0].depth_m - 7.0) < 0.5


def test_reset_restarts_ids(rng):
    person = synth.Mover(x_m=0.0, z_m=6.0, width_m=0.6, height_m=1.75, vx_mps=0.5)
    tracker = ObjectTracker(synth.rig(), ObjectParams(), seed=1)
    frames = list(synth.walk([person], 5, FPS, 0.0, 0.0, rng))
    for t, m, d, _ in frames:
        first = tracker.update(m, d, t)
    tracker.reset()
    for t, m, d, _ in frames:
        second = tracker.update(m, d, t)
    assert [o.id for o in first.objects] == [o.id for o in second.objects] == [1]


def test_ground_like_window_equals_full_image_crop():
    from casnav.objects.mask import ground_like

    depth = synth.background_depth()
    d = (synth.F_PX * synth.BASELINE_M / depth).astype(np.float32)
    d[100:140, 50:70] = 4.0  # an upright object
    full = ground_like(d, synth.BASELINE_M)
    assert full[200:230, :].mean() > 0.95      # the ground near the camera
    assert not full[102:138, 52:68].any()      # the object
    for win in [(0, 0, 320, 240), (40, 90, 100, 200), (300, 230, 320, 240)]:
        x0, y0, x1, y1 = win
        np.testing.assert_array_equal(ground_like(d, synth.BASELINE_M, window=win), full[y0:y1, x0:x1])


def test_person_silhouette_with_moving_legs_gets_whole_body(rng):
    """Head, torso, arms and two separate legs at 5 m in front of a wall and above the ground;
    only leg points move: the mask is the whole silhouette and not the ground between the feet."""
    z_person = 5.0
    depth = synth.background_depth()
    body = np.zeros(depth.shape, np.uint8)
    cx, feet = 150, int(synth.CY + synth.F_PX * synth.CAMERA_HEIGHT_M / z_person)   # feet row
    px_m = synth.F_PX / z_person                                                  # px per metre
    top = int(feet - 1.75 * px_m)
    cv2.circle(body, (cx, top + int(0.12 * px_m)), int(0.11 * px_m), 1, -1)                       # head
    cv2.rectangle(body, (cx - int(0.2 * px_m), top + int(0.24 * px_m)), (cx + int(0.2 * px_m), feet - int(0.85 * px_m)), 1, -1)
    cv2.rectangle(body, (cx - int(0.3 * px_m), top + int(0.28 * px_m)), (cx - int(0.2 * px_m), feet - int(0.95 * px_m)), 1, -1)
    cv2.rectangle(body, (cx + int(0.2 * px_m), top + int(0.28 * px_m)), (cx + int(0.3 * px_m), feet - int(0.95 * px_m)), 1, -1)
    cv2.rectangle(body, (cx - int(0.18 * px_m), feet - int(0.85 * px_m)), (cx - int(0.04 * px_m), feet - 1), 1, -1)  # legs
    cv2.rectangle(body, (cx + int(0.04 * px_m), feet - int(0.85 * px_m)), (cx + int(0.18 * px_m), feet - 1), 1, -1)
    person = body.astype(bool)
    depth[person] = z_person
    legs = person.copy()
    legs[:feet - int(0.85 * px_m)] = False
    ly, lx = np.nonzero(legs)
    pick = rng.choice(len(lx), 15, replace=False)
    leg_pts = np.column_stack([lx[pick], ly[pick]]).astype(np.float32)
    static = np.column_stack([rng.uniform(0, synth.W, 200), rng.uniform(0, synth.H, 200)]).astype(np.float32)
    pts = np.vstack([leg_pts, static])
    moving = np.r_[np.ones(15, bool), np.zeros(200, bool)]
    ij = pts.astype(np.int64)
    z = depth[ij[:, 1], ij[:, 0]]
    tracker = ObjectTracker(synth.rig(), ObjectParams(min_hits=1), seed=0)
    frame = tracker.update(synth.motion_estimate(pts, z, moving), synth.depth_map(depth), 0.0)
    assert len(frame.objects) == 1
    got = frame.mask == frame.objects[0].id
    assert (got & person).sum() / person.sum() > 0.95          # head, torso and arms included
    assert (got & ~person).sum() < 0.05 * person.sum()        # nothing else (ground, wall)
    ys, xs = np.nonzero(person)
    assert box_iou(frame.objects[0].box, (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)) > 0.9


def test_static_structure_flagged_moving_is_not_reported(rng):
    # the motion stage flags points on a bollard the wearer walks towards (a motion-stage error):
    # its ground velocity is ~0, so it is not an independently moving object
    bollard = synth.Mover(x_m=0.4, z_m=6.0, width_m=0.3, height_m=1.0)
    out = run([bollard], 25, cam_speed=1.3, yaw_rate=0.05, rng=rng)
    assert all(f.objects == () for _, f, _, _ in out)
    slow_walker = synth.Mover(x_m=0.4, z_m=6.0, width_m=0.6, height_m=1.75, vx_mps=0.7)
    out = run([slow_walker], 25, cam_speed=1.3, yaw_rate=0.05, rng=rng)
    assert sum(len(f.objects) == 1 for _, f, _, _ in out[5:]) >= 18


def test_false_moving_points_on_the_ground_are_no_object(rng):
    # a person at 5 m, and a patch of ground beside him (shadow, texture) whose points the motion
    # stage wrongly flags: the ground group is dropped, the person keeps his own box
    person = synth.Mover(x_m=0.2, z_m=5.0, width_m=0.6, height_m=1.75, vx_mps=0.8)
    z_patch = 4.2
    v = synth.CY + synth.F_PX * synth.CAMERA_HEIGHT_M / z_patch      # ground row at that depth
    u = synth.CX + synth.F_PX * -1.2 / z_patch                       # 1.2 m left of the axis

    def frames(params):
        tracker = ObjectTracker(synth.rig(), params, seed=1)
        out = []
        for t, motion, depth, truth in synth.walk([person], 8, FPS, 0.0, 0.0, np.random.default_rng(5)):
            patch = np.column_stack([rng.uniform(u - 25, u + 25, 10), rng.uniform(v - 6, v + 6, 10)])
            ij = np.clip(patch.astype(np.int64), 0, [synth.W - 1, synth.H - 1])
            p = np.vstack([motion.points_px, patch]).astype(np.float32)
            z = np.r_[motion.depth_m, depth.depth_m[ij[:, 1], ij[:, 0]]].astype(np.float32)
            moving = np.r_[motion.moving, np.ones(len(patch), bool)]
            m = synth.motion_estimate(p, z, moving, motion.ego_R, motion.ego_t_m)
            out.append((tracker.update(m, depth, t), truth[0][2]))
        return out[3:]

    for frame, rect in frames(ObjectParams()):
        assert len(frame.objects) == 1
        assert box_iou(frame.objects[0].box, rect) > 0.6
    # without the test the patch is an object (or widens the person's box)
    assert any(len(f.objects) > 1 or box_iou(f.objects[0].box, r) < 0.6 for f, r in frames(ObjectParams(ground_max_frac=1.0)))



def _terraced(depth, rect):
    """The DepthMap with the background's disparity rounded to whole pixels (outside ``rect``), as
    a matcher's ground comes out in flat terraces: the local gradient test sees no slope there."""
    d = depth.disparity_px.copy()
    x0, y0, x1, y1 = rect
    q = np.maximum(np.round(d), 0.05)
    q[y0:y1, x0:x1] = d[y0:y1, x0:x1]
    q = q.astype(np.float32)
    fb = synth.F_PX * synth.BASELINE_M
    z = (fb / q).astype(np.float32)
    return DepthMap(q, z, (z ** 2 * 0.25 / fb).astype(np.float32), depth.confidence)


@pytest.mark.parametrize("plane", [True, False])
def test_ground_plane_keeps_the_mask_off_terraced_ground(rng, plane):
    # a person at 6 m whose legs move, on ground whose disparity is in 1 px terraces: the fitted
    # plane finds the ground pixels at the feet, the vertical-gradient test alone lets the mask in
    person = synth.Mover(x_m=0.3, z_m=6.0, width_m=0.6, height_m=1.75, vx_mps=0.8, moving_part=(0.6, 1.0))
    tracker = ObjectTracker(synth.rig(), ObjectParams(ground_plane=plane), seed=3)
    for t, motion, depth, truth in synth.walk([person], 5, FPS, 0.0, 0.0, rng):
        frame = tracker.update(motion, _terraced(depth, truth[0][2]), t)
    x0, y0, x1, y1 = truth[0][2]
    got = frame.mask == frame.objects[0].id
    outside = (got.sum() - got[y0:y1, x0:x1].sum()) / got.sum()
    if plane:
        assert outside < 0.05, outside
        assert box_iou(frame.objects[0].box, truth[0][2]) > 0.8
    else:
        assert outside > 0.15, outside


def test_box_seeds_leave_out_only_ground_seeds_outside_the_mask():
    labels = np.zeros((40, 60), np.uint16)
    labels[5:25, 10:20] = 2
    ground = np.zeros((40, 60), bool)
    ground[30:, :] = True
    seeds = np.array([[15.0, 10.0],    # in the mask
                      [40.0, 10.0],    # outside it, not ground: the object's own (a car's body)
                      [15.0, 35.0],    # outside it, on the ground: left out
                      [15.0, 28.0]])   # in neither
    keep = ObjectTracker._box_seeds(seeds, labels, 2, ground)
    assert keep.tolist() == [True, True, False, True]
    assert ObjectTracker._box_seeds(seeds, labels, 2, None).all()
    labels[35, 15] = 2                 # a ground pixel the mask took (the feet) keeps its seed
    assert ObjectTracker._box_seeds(seeds, labels, 2, ground)[2]
    labels[35, 15] = 0
    # a seed too far for its height above the ground to be known stays, whatever its pixel says
    d = np.array([3.0, 3.0, 1.5, np.nan])
    assert ObjectTracker._box_seeds(seeds, labels, 2, ground, d, 2.0).tolist() == [True, True, True, True]
    assert ObjectTracker._box_seeds(seeds, labels, 2, ground, d, 1.0).tolist() == [True, True, False, True]


def test_far_points_on_ground_like_pixels_do_not_drop_a_group():
    # a far car's bottom corners lie on pixels the gradient test calls ground (the matcher's blur
    # of its lower edge into the road): with ground_group_near_only only points near enough for
    # the test to mean something (``_ground_seed_min_disparity``) count towards ground_max_frac
    ground = np.ones((240, 320), bool)
    seeds = np.array([[150.0, 100.0], [170.0, 102.0], [160.0, 90.0]])
    fb = synth.F_PX * synth.BASELINE_M
    near_only = ObjectTracker(synth.rig(), ObjectParams(ground_group_near_only=True))
    d_min = near_only._ground_seed_min_disparity()
    far_m = np.full(3, fb / (0.5 * d_min))
    near_m = np.full(3, fb / (2.0 * d_min))
    assert not near_only._on_ground(seeds, ground, far_m)
    assert near_only._on_ground(seeds, ground, near_m)
    assert near_only._on_ground(seeds, ground, np.r_[near_m[:2], far_m[2]])   # 2 of 3 still > 0.5
    assert not near_only._on_ground(seeds, ground, np.r_[near_m[0], far_m[1:]])
    every = ObjectTracker(synth.rig(), ObjectParams(ground_group_near_only=False))
    assert every._on_ground(seeds, ground, far_m) and every._on_ground(seeds, ground)
    assert not near_only._on_ground(seeds, np.zeros_like(ground), near_m)


def test_ground_seed_disparity_bound_follows_the_height_precision():
    p = ObjectParams(ground_seed_sigmas=1.5)
    d_min = ObjectTracker(synth.rig(), p)._ground_seed_min_disparity()
    # there, camera height * sigma_d / d is ground_height_m / 1.5
    assert d_min * p.ground_height_m / 1.5 == pytest.approx(p.camera_height_m * p.ground_disparity_sigma_px)
    assert ObjectTracker(synth.rig(), ObjectParams(ground_seed_sigmas=0))._ground_seed_min_disparity() == 0


def test_two_halves_of_a_far_object_are_one_object(rng):
    # two parts at 14 m, 0.8 m apart (less than join_gap_m), moving together, whose size-prior
    # boxes, sized at the mode depth, stay more than merge_gap_m apart (sized 1 disparity sigma
    # nearer, size_disparity_sigmas, they are 0.42 m apart and one detection holds both)
    halves = [synth.Mover(x_m=x, z_m=14.0, width_m=1.4, height_m=1.4, vx_mps=-1.5, n_points=12)
              for x in (-1.1, 1.1)]
    at_mode = ObjectParams(size_disparity_sigmas=0.0)
    joined = run(halves, 8, rng=rng, params=at_mode)[-1]
    apart = run(halves, 8, rng=np.random.default_rng(5), params=replace(at_mode, join_adjacent_tracks=False))[-1]
    assert len(apart[1].objects) == 2
    t, frame, truth, _ = joined
    assert len(frame.objects) == 1
    obj = frame.objects[0]
    union = (min(r[2][0] for r in truth), min(r[2][1] for r in truth),
             max(r[2][2] for r in truth), max(r[2][3] for r in truth))
    assert box_iou(obj.box, union) > 0.7
    for r in truth:  # both halves' pixels carry the object's id
        x0, y0, x1, y1 = r[2]
        assert (frame.mask[y0:y1, x0:x1] == obj.id).mean() > 0.5


def _with_silhouette_ghosts(frames, n_ghost, rng):
    """The frames of ``synth.walk`` with ``n_ghost`` moving points just outside the first mover's
    right edge, at the depth behind it (tracks on a silhouette move with the mover but sample the
    background's depth)."""
    for t, motion, depth, truth in frames:
        x0, y0, x1, y1 = truth[0][2]
        gp = np.column_stack([np.full(n_ghost, x1 + 1.5), rng.uniform(y0 + 2, synth.CY + 18, n_ghost)])
        gz = depth.depth_m[gp[:, 1].astype(int), gp[:, 0].astype(int)]
        p = np.concatenate([motion.points_px, gp]).astype(np.float32)
        z = np.concatenate([motion.depth_m, gz]).astype(np.float32)
        moving = np.concatenate([motion.moving, np.ones(n_ghost, bool)])
        yield t, synth.motion_estimate(p, z, moving, motion.ego_R, motion.ego_t_m), depth, truth


@pytest.mark.parametrize("radius_px, ghost_reported", [(5, False), (0, True)])
def test_silhouette_tracks_with_the_depth_behind_make_no_ghost(rng, radius_px, ghost_reported):
    person = synth.Mover(x_m=0.0, z_m=4.0, width_m=0.6, height_m=1.75, vx_mps=0.8, n_points=20)
    tracker = ObjectTracker(synth.rig(), ObjectParams(contour_radius_px=radius_px), seed=3)
    frames = _with_silhouette_ghosts(synth.walk([person], 6, FPS, 0.0, 0.0, rng), 8, rng)
    for t, motion, depth, truth in frames:
        assert depth.depth_m[int(synth.CY), int(truth[0][2][2] + 1.5)] == pytest.approx(synth.WALL_M)
        frame = tracker.update(motion, depth, t)
    depths = sorted(o.depth_m for o in frame.objects)
    assert depths and abs(depths[0] - 4.0) < 0.3              # the person
    assert any(z > 15.0 for z in depths) == ghost_reported    # a "mover" at the wall behind him
    if not ghost_reported:
        assert len(frame.objects) == 1 and set(np.unique(frame.mask)) == {0, frame.objects[0].id}


def test_an_object_passing_behind_a_mover_is_not_a_ghost(rng):
    person = synth.Mover(x_m=0.0, z_m=4.0, width_m=0.6, height_m=1.75, vx_mps=0.8, n_points=20)
    car = synth.Mover(x_m=1.6, z_m=14.0, width_m=4.0, height_m=1.5, vx_mps=-1.5, n_points=20)
    out = run([person, car], 6, rng=rng)
    depths = sorted(o.depth_m for o in out[-1][1].objects)
    assert len(depths) == 2 and abs(depths[1] - 14.0) < 1.0
