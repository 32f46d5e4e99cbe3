import pytest

from casnav.evaluate.object_metrics import FrameRecord, score_objects
from casnav.evaluate.object_metrics import ObjectScores as ObjectScoresType
from casnav.evaluate.params import EvalParams
from casnav.types import GTObject

FPS = 10.0


def gt(oid, box, z, x=0.0, moving=True, visible=500):
    return GTObject(oid, box, z, (x, 0.0, z), (0.0, 0.0, 0.0), moving, visible)


def det(did, box, z, approaching=False, velocity=(0.0, 0.0, 0.0)):
    return {"id": did, "box": list(box), "depth_m": z, "position_m": [0, 0, z], "velocity_mps": velocity,
            "approaching": approaching, "ttc_s": None, "score": 0.9}


def approaching_clip(n=20, z0=12.0, speed=2.0, detect_from=0, det_box_shift=0, det_approach=True, nearest=True):
    """One GT object coming at ``speed`` m/s from z0; detections from frame ``detect_from``."""
    frames = []
    for k in range(n):
        t = k / FPS
        z = z0 - speed * t
        box = (100, 50, 140, 130)
        g = (gt(1, box, z),)
        d = ()
        if k >= detect_from:
            b = (box[0] + det_box_shift, box[1], box[2] + det_box_shift, box[3])
            d = (det(7, b, z * 1.02, approaching=det_approach),)
        frames.append(FrameRecord(k, t, g, d, 7 if (d and nearest) else None))
    return frames


def test_perfect():
    s, _ = score_objects(approaching_clip(), 2.0)
    assert (s.tp, s.fp, s.fn) == (20, 0, 0)
    assert s.f1 == 1.0 and s.nearest_hit_rate == 1.0 and s.approach_accuracy == 1.0
    assert s.median_depth_error_rel == pytest.approx(0.02)
    assert s.false_alarms == 0 and s.false_alarms_per_min == 0.0
    # the object enters the 10 m range at t = 1.0 s and is detected in that frame
    assert s.delays_s == (pytest.approx(0.0),) and s.missed_warnings == 0


def test_empty_detections():
    frames = [FrameRecord(f.frame, f.t_s, f.gt, (), None) for f in approaching_clip()]
    s, _ = score_objects(frames, 2.0)
    assert (s.tp, s.fp, s.fn) == (0, 0, 20)
    assert s.precision is None and s.recall == 0.0 and s.f1 == 0.0
    assert s.nearest_hit_rate == 0.0 and s.median_delay_s is None and s.missed_warnings == 1


def test_shifted_boxes_are_fp_and_fn():
    # IoU of the 40 px wide boxes shifted by 25 px = 15/65 < 0.3
    s, m = score_objects(approaching_clip(det_box_shift=25), 2.0)
    assert (s.tp, s.fp, s.fn) == (0, 20, 20)
    assert s.false_alarms == 1                          # one run of the same id
    assert s.false_alarms_per_min == pytest.approx(30.0)
    # shifted by 10 px: IoU = 30/50 = 0.6 -> matched
    s2, _ = score_objects(approaching_clip(det_box_shift=10), 2.0)
    assert s2.tp == 20 and s2.fp == 0


def test_extra_detection_runs_count_as_false_alarms():
    frames = approaching_clip()
    out = []
    for f in frames:
        extra = (det(9, (250, 10, 290, 90), 5.0),) if f.frame in (2, 3, 4, 10, 11) else ()
        out.append(FrameRecord(f.frame, f.t_s, f.gt, f.detections + extra, f.nearest))
    s, _ = score_objects(out, 2.0)
    assert s.tp == 20 and s.fp == 5 and s.false_alarms == 2
    assert s.precision == pytest.approx(20 / 25)


def test_delay_and_wrong_nearest():
    # enters 10 m at t = 1.0 s (frame 10), first detected at frame 13
    s, _ = score_objects(approaching_clip(detect_from=13, nearest=False), 2.0)
    assert s.delays_s == (pytest.approx(0.3),)
    assert s.nearest_hit_rate == 0.0


def test_wrong_approaching_flag():
    s, _ = score_objects(approaching_clip(det_approach=False), 2.0)
    assert s.approach_accuracy == 0.0 and s.approach_scored == 20


def test_dont_care_and_static_objects():
    frames = []
    for k in range(5):
        small = gt(2, (10, 10, 14, 20), 6.0, visible=30)           # too small: don't care
        far = gt(3, (200, 60, 204, 70), 35.0)                       # too far: don't care
        parked = gt(4, (50, 100, 120, 140), 8.0, moving=False)      # static: background
        d = (det(1, (10, 10, 14, 20), 6.0), det(2, (200, 60, 204, 70), 35.0), det(3, (50, 100, 120, 140), 8.0))
        frames.append(FrameRecord(k, k / FPS, (small, far, parked), d, 3))
    s, m = score_objects(frames, 0.5, EvalParams())
    assert (s.tp, s.fp, s.fn) == (0, 5, 0)
    assert all(mm.fp == (3,) and set(mm.ignored) == {1, 2} for mm in m)
    assert s.nearest_frames == 0 and s.nearest_hit_rate is None


def walker_and_car(t, car_speed_mps):
    """GT at time t: a near walker receding at 1 m/s and a car coming from 15 m at car_speed_mps."""
    return (gt(1, (20, 50, 60, 150), 4.0 + 1.0 * t, x=-1.0),
            gt(2, (200, 80, 300, 140), 15.0 - car_speed_mps * t, x=2.0))


def test_nearest_is_most_urgent_by_ttc():
    # a near receding walker and a far approaching car: the car is the most urgent
    frames = []
    for k in range(10):
        t = k / FPS
        walker, car = walker_and_car(t, 8.0)
        d = (det(11, walker.box, walker.depth_m), det(12, car.box, car.depth_m, approaching=True))
        frames.append(FrameRecord(k, t, (walker, car), d, 12))
    s, m = score_objects(frames, 1.0)
    assert all(mm.gt_nearest == 2 for mm in m)
    assert s.nearest_hit_rate == 1.0
    assert s.approach_accuracy == 1.0


def test_recall_within_the_warning_range():
    # an object at 5 m missed, one at 15 m found in 10 frames: recall 0.5, within 10 m 0.0
    frames = []
    for k in range(10):
        g = (gt(1, (100, 50, 140, 130), 5.0), gt(2, (200, 80, 220, 110), 15.0))
        frames.append(FrameRecord(k, k / FPS, g, (det(8, (200, 80, 220, 110), 15.0),), 8))
    s, _ = score_objects(frames, 1.0)
    assert s.recall == pytest.approx(0.5)
    assert s.warn_range_counted == 10 and s.recall_within_warn_range == 0.0
    assert (s + s).recall_within_warn_range == 0.0 and (s + s).warn_range_counted == 20
    assert s.to_dict()["recall_within_warn_range"] == 0.0
    s2, _ = score_objects(frames, 1.0, EvalParams(warn_range_m=20.0))
    assert s2.recall_within_warn_range == pytest.approx(0.5)
    assert ObjectScoresType().recall_within_warn_range is None


def test_warning_lead_time_is_the_gt_ttc_when_an_approaching_object_is_first_detected():
    # from 12 m at 2 m/s, first detected at frame 13 (t 1.3 s): 9.4 m left, TTC 4.7 s
    s, _ = score_objects(approaching_clip(detect_from=13), 2.0)
    assert s.warning_ttcs_s == (pytest.approx(4.7, rel=1e-6),) and s.missed_approaching == 0
    assert s.median_warning_ttc_s == s.min_warning_ttc_s == pytest.approx(4.7, rel=1e-6)
    d = s.to_dict()
    assert d["approaching_objects"] == 1 and d["min_warning_ttc_s"] == pytest.approx(4.7, abs=1e-4)
    # from the first frame: 12 m at 2 m/s, 6 s
    s0, _ = score_objects(approaching_clip(), 2.0)
    assert s0.warning_ttcs_s == (pytest.approx(6.0, rel=1e-6),)
    # pooled over two clips: the worst case is the later warning
    both = s + s0
    assert both.min_warning_ttc_s == pytest.approx(4.7, rel=1e-6) and both.median_warning_ttc_s == pytest.approx(5.35)
    # never detected: a missed approaching hazard, no lead time
    frames = [FrameRecord(f.frame, f.t_s, f.gt, (), None) for f in approaching_clip()]
    sm, _ = score_objects(frames, 2.0)
    assert sm.missed_approaching == 1 and sm.warning_ttcs_s == () and sm.min_warning_ttc_s is None
    assert sm.to_dict()["approaching_objects"] == 1


def test_objects_that_do_not_approach_have_no_lead_time():
    # a walker receding and one standing still, both detected: no approaching hazard at all
    frames = []
    for k in range(10):
        t = k / FPS
        away = gt(1, (20, 50, 60, 150), 4.0 + 1.0 * t, x=-1.0)
        still = gt(2, (200, 80, 240, 160), 6.0, x=2.0)
        d = (det(11, away.box, away.depth_m), det(12, still.box, still.depth_m))
        frames.append(FrameRecord(k, t, (away, still), d, 11))
    s, _ = score_objects(frames, 1.0)
    assert s.tp == 20 and s.warning_ttcs_s == () and s.missed_approaching == 0
    assert s.to_dict()["approaching_objects"] == 0 and s.median_warning_ttc_s is None


def _walker_and_car_frames(reported, n=20):
    """n frames at ``FPS`` of a receding walker (nearer, less urgent) and an approaching car;
    ``reported(k, walker_det, car_det)`` gives frame k's (detections, nearest id)."""
    frames = []
    for k in range(n):
        t = k / FPS
        walker, car = walker_and_car(t, 4.0)
        dw, dc = det(11, walker.box, walker.depth_m), det(12, car.box, car.depth_m, approaching=True)
        d, nearest = reported(k, dw, dc)
        frames.append(FrameRecord(k, t, (walker, car), d, nearest))
    return frames


def test_nearest_misses_by_kind_and_in_the_start_up():
    # 20 frames at 10 fps: frames 0-3 nothing reported, 4-5 only the walker, 6-7 both with the
    # walker named nearest, from 8 on both with the car named nearest
    frames = _walker_and_car_frames(lambda k, dw, dc: ((), None) if k < 4 else ((dw,), 11) if k < 6
                                    else ((dw, dc), 11 if k < 8 else 12))
    s, _ = score_objects(frames, 2.0, EvalParams(startup_s=0.5))
    assert s.nearest_frames == 20 and s.nearest_hits == 12
    assert (s.nearest_miss_nothing, s.nearest_miss_others, s.nearest_miss_ranked) == (4, 2, 2)
    # the first 0.5 s are frames 0-4: 5 frames, all missed
    assert (s.startup_nearest_frames, s.startup_nearest_misses) == (5, 5)
    assert s.nearest_hit_rate_after_startup == pytest.approx(12 / 15)
    d = (s + s).to_dict()
    assert (d["nearest_miss_nothing"], d["nearest_miss_others"], d["nearest_miss_ranked"]) == (8, 4, 4)
    assert (d["startup_nearest_frames"], d["startup_nearest_misses"]) == (10, 10)
    assert d["nearest_hit_rate_after_startup"] == pytest.approx(0.8)
    # with no start-up window every frame is after it
    s0, _ = score_objects(frames, 2.0, EvalParams(startup_s=0.0))
    assert s0.startup_nearest_frames == 0 and s0.nearest_hit_rate_after_startup == s0.nearest_hit_rate


def test_object_scores_after_the_start_up():
    # the same 20 frames: in the first 0.5 s (frames 0-4) frames 0-3 report nothing (2 misses
    # each) and frame 4 the walker only (1 miss); a false detection in frame 2 and in frame 12
    def reported(k, dw, dc):
        d = () if k < 4 else (dw,) if k < 6 else (dw, dc)
        return (d + (det(13, (280, 10, 300, 40), 9.0),) if k in (2, 12) else d), None

    frames = _walker_and_car_frames(reported)
    s, _ = score_objects(frames, 2.0, EvalParams(startup_s=0.5))
    assert (s.tp, s.fp, s.fn) == (30, 2, 10)
    assert (s.startup_tp, s.startup_fp, s.startup_fn) == (1, 1, 9)
    # after it: frame 5 (walker only: 1 tp, 1 fn) and frames 6-19 (2 tp each), one false alarm
    assert s.precision_after_startup == pytest.approx(29 / 30)
    assert s.recall_after_startup == pytest.approx(29 / 30)
    assert s.f1_after_startup == pytest.approx(58 / 60)
    assert s.f1 < s.f1_after_startup
    d = (s + s).to_dict()
    assert (d["startup_tp"], d["startup_fp"], d["startup_fn"]) == (2, 2, 18)
    assert d["f1_after_startup"] == pytest.approx(round(58 / 60, 4))
    # with no start-up window every frame is after it
    s0, _ = score_objects(frames, 2.0, EvalParams(startup_s=0.0))
    assert s0.startup_tp == s0.startup_fp == s0.startup_fn == 0 and s0.f1_after_startup == s0.f1


def test_velocity_error_over_matches_that_report_a_velocity():
    # GT moves at (1, 0, -2) m/s; the detector reports (1, 0, -1) (error 1 m/s) in frames 0-9,
    # (1, 0, -2) (exact) in 10-14, and no velocity yet (None) in 15-19, which are not counted
    frames = []
    for k in range(20):
        box = (100, 50, 140, 130)
        g = (GTObject(1, box, 8.0, (0.0, 0.0, 8.0), (1.0, 0.0, -2.0), True, 500),)
        v = (1.0, 0.0, -1.0) if k < 10 else (1.0, 0.0, -2.0) if k < 15 else None
        frames.append(FrameRecord(k, k / FPS, g, (det(7, box, 8.0, velocity=v),), 7))
    s, _ = score_objects(frames, 2.0)
    assert len(s.velocity_errors_mps) == 15
    assert s.median_velocity_error_mps == pytest.approx(1.0)
    assert s.to_dict()["median_velocity_error_mps"] == pytest.approx(1.0)
    assert ObjectScoresType().median_velocity_error_mps is None
