import numpy as np

from casnav.objects.params import ObjectParams
from casnav.objects.stage import ObjectTracker
from casnav.objects.tracking import MultiObjectTracker, Track, box_overlap_of_smaller
from casnav.rig import Rig
from casnav.types import MotionEstimate


def test_box_overlap_of_smaller():
    assert box_overlap_of_smaller((0, 0, 10, 10), (2, 2, 6, 6)) == 1.0
    assert box_overlap_of_smaller((0, 0, 10, 10), (5, 0, 15, 10)) == 0.5
    assert box_overlap_of_smaller((0, 0, 10, 10), (10, 0, 20, 10)) == 0.0


def _track(i, box, z, hits, det_index):
    x = np.array([0.0, 0.0, z, 0.0, 0.0, 0.0])
    return Track(i, x, np.eye(6), np.asarray(box, float), hits=hits, confirmed=True, det_index=det_index)


def test_duplicate_track_dropped_keeps_measured_older_one():
    mt = MultiObjectTracker(200.0, 160.0, 120.0, 0.075, ObjectParams())
    old = _track(1, (100, 100, 140, 180), 5.0, hits=8, det_index=0)
    dup = _track(2, (105, 110, 138, 175), 5.2, hits=3, det_index=1)
    other_depth = _track(3, (104, 104, 136, 170), 12.0, hits=3, det_index=2)
    apart = _track(4, (200, 100, 240, 180), 5.0, hits=3, det_index=3)
    kept = mt.without_duplicates([old, dup, other_depth, apart])
    assert [t.id for t in kept] == [1, 3, 4]
    # a coasting track yields to the one measured this frame
    old.det_index = None
    old.missed = 1
    assert [t.id for t in mt.without_duplicates([old, dup])] == [2]


def _estimate(ids, moving):
    n = len(ids)
    pts = np.column_stack([np.arange(n, dtype=np.float32) * 3 + 10, np.full(n, 50, np.float32)])
    return MotionEstimate(pts, np.asarray(ids, np.int64), np.full(n, 5.0, np.float32),
                          np.zeros(n, np.float32), np.asarray(moving, np.float32), np.asarray(moving, bool))


def test_moving_memory_by_track_id():
    rig = Rig.from_rectified(200.0, 160.0, 120.0, 0.075, 320, 240)
    tr = ObjectTracker(rig, ObjectParams(moving_memory_frames=2))
    assert tr._recently_moving(_estimate([1, 2, 3], [True, False, False])).tolist() == [True, False, False]
    # id 1 flagged one and two frames ago: still evidence; a new id 4 is not
    assert tr._recently_moving(_estimate([1, 2, 4], [False, False, False])).tolist() == [True, False, False]
    assert tr._recently_moving(_estimate([1, 2, 4], [False, True, False])).tolist() == [True, True, False]
    assert tr._recently_moving(_estimate([1, 2, 4], [False, False, False])).tolist() == [False, True, False]
    off = ObjectTracker(rig, ObjectParams())
    off._recently_moving(_estimate([1], [True]))
    assert off._recently_moving(_estimate([1], [False])).tolist() == [False]


def test_adjacent_parts_at_one_depth_are_reported_as_one_object():
    mt = MultiObjectTracker(200.0, 160.0, 120.0, 0.075, ObjectParams())
    # at 14 m, join_gap_m = 1 m is 14.3 px: boxes 10 px apart are parts of one far car
    a = _track(1, (100, 100, 120, 115), 14.0, hits=8, det_index=0)
    b = _track(2, (130, 101, 150, 116), 14.5, hits=4, det_index=1)
    apart = _track(3, (170, 100, 190, 115), 14.0, hits=4, det_index=2)        # 20 px from the union
    other_depth = _track(4, (152, 100, 165, 115), 25.0, hits=4, det_index=3)  # behind it
    assert [t.id for t in mt.joined_adjacent([a, b, apart, other_depth])] == [1, 3, 4]
    assert a.report_box.tolist() == [100, 100, 150, 116]
    assert a.part_det_indices == (1,)
    assert apart.report_box is None and apart.part_det_indices == ()
    off = MultiObjectTracker(200.0, 160.0, 120.0, 0.075, ObjectParams(join_gap_m=0.5))
    assert [t.id for t in off.joined_adjacent([a, b, apart, other_depth])] == [1, 2, 3, 4]
    assert a.report_box is None  # each call starts afresh


def test_adjacent_tracks_moving_apart_stay_two_objects():
    mt = MultiObjectTracker(200.0, 160.0, 120.0, 0.075, ObjectParams())
    left = _track(1, (100, 100, 120, 150), 5.0, hits=8, det_index=0)
    right = _track(2, (125, 100, 145, 150), 5.0, hits=8, det_index=1)
    for tr, vx in ((left, 1.4), (right, -1.4)):  # two people passing each other
        tr.x[3] = vx
        tr.P = np.eye(6) * 0.01
    assert [t.id for t in mt.joined_adjacent([left, right])] == [1, 2]
    right.x[3] = 1.3  # walking side by side: one group
    assert [t.id for t in mt.joined_adjacent([left, right])] == [1]
