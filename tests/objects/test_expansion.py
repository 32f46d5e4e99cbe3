import numpy as np
import pytest

from casnav.objects.expansion import PointHistory, expansion_ratio, range_rate_from_expansion
from casnav.objects.params import ObjectParams
from casnav.objects.stage import ObjectTracker
from casnav.objects.tracking import Detection, MultiObjectTracker
from casnav.types import MotionEstimate
from tests.objects import synth

FPS = 15.0


def similarity(pts, scale, angle, shift):
    c, s = np.cos(angle), np.sin(angle)
    return pts @ (scale * np.array([[c, s], [-s, c]])) + shift


def test_expansion_ratio_recovers_the_scale_within_its_sigma(rng):
    errs = []
    for _ in range(200):
        then = rng.uniform(0, 40, (12, 2)) + 100
        now = similarity(then, 1.08, 0.02, (5.0, -3.0)) + rng.normal(0, 0.3, then.shape)
        e, sigma = expansion_ratio(now, then)
        errs.append((e - 1.08) / sigma)
    errs = np.abs(errs)
    assert np.median(errs) < 1.0          # the sigma is not too small ...
    assert np.median(errs) > 0.2          # ... nor uselessly large
    assert np.mean(errs > 3) < 0.05


def test_expansion_ratio_ignores_a_sliding_point_and_grows_uncertain_when_not_rigid(rng):
    then = rng.uniform(0, 40, (10, 2))
    now = similarity(then, 0.9, 0.0, (0.0, 0.0))
    now[3] += (15.0, -9.0)                # one point slid onto the background
    e, sigma = expansion_ratio(now, then)
    assert abs(e - 0.9) < 0.02
    legs = now.copy()
    legs[:5] += rng.normal(0, 4.0, (5, 2))  # half the points swing (non-rigid)
    assert expansion_ratio(legs, then)[1] > 1.5 * sigma


def test_expansion_ratio_needs_three_separated_points():
    assert expansion_ratio(np.zeros((2, 2)), np.zeros((2, 2))) is None
    tight = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    assert expansion_ratio(tight * 1.1, tight, ObjectParams(expansion_min_pair_px=6.0)) is None


def test_range_rate_from_expansion():
    rate, sigma = range_rate_from_expansion(10.0, 1.1, 0.02, 0.5)  # 10 % larger in 0.5 s
    assert rate == pytest.approx(-2.0)
    assert sigma == pytest.approx(0.4)
    assert range_rate_from_expansion(10.0, 0.95, 0.0, 0.5)[0] == pytest.approx(1.0)


def test_point_history_finds_the_oldest_frame_holding_the_points():
    h = PointHistory(3)
    for k in range(5):  # frames 0..4; only the last 3 kept
        ids = np.array([9, 1, 2, 3]) if k >= 3 else np.array([1, 2, 7])
        h.push(k * 0.1, ids, np.column_stack([ids * 10.0 + k, ids * 1.0]))
    t, present, pos, back = h.oldest_with(np.array([1, 2, 3]), 3)
    assert t == pytest.approx(0.3) and back == 2 and present.all()
    assert pos[:, 0] == pytest.approx([13.0, 23.0, 33.0])
    t, present, pos, back = h.oldest_with(np.array([1, 2, 3]), 2)  # frame 2 has 1 and 2 only
    assert t == pytest.approx(0.2) and back == 3 and list(present) == [True, True, False]
    assert h.oldest_with(np.array([5, 6, 8]), 1) is None


def test_tracker_fuses_the_measured_rate_with_the_ranges(rng):
    # a car at 14 m closing at 4 m/s whose stereo range is poor (0.15 px disparity noise = 1.8 m)
    f, b, dt = 220.0, 0.075, 1 / FPS

    def final_rate(with_rate):
        trk = MultiObjectTracker(f, 160.0, 120.0, b, ObjectParams())
        for k in range(8):
            z = 14.0 - 4.0 * dt * k
            sz = z * z * 0.15 / (f * b)
            zm = z + rng.normal(0, sz)
            box = (160 - 0.9 * f / zm, 120 - 0.7 * f / zm, 160 + 0.9 * f / zm, 120 + 0.7 * f / zm)
            rate = (-4.0 + rng.normal(0, 0.8), 0.8) if with_rate else (None, None)
            trk.step([Detection(box, zm, trk.backproject(160.0, 120.0, zm), sz, 1.0, *rate)],
                     np.eye(3), np.zeros(3), k * dt)
        return trk.range_rate_mps(max(trk.tracks, key=lambda tr: tr.hits))

    with_rate = np.array([final_rate(True) for _ in range(20)])
    ranges_only = np.array([final_rate(False) for _ in range(20)])
    assert np.sqrt(np.mean((with_rate + 4.0) ** 2)) < 0.5 * np.sqrt(np.mean((ranges_only + 4.0) ** 2))
    assert np.median(np.abs(with_rate + 4.0)) < 0.6


def closing_car_frames(rng, n_frames, z0_m=14.0, speed_mps=4.0):
    """A static camera, static background points and a rigid car front (1.8 x 1.4 m, 15 points
    with stable track ids) closing head-on; point depths carry 10 % stereo noise."""
    bg = np.column_stack([rng.uniform(0, synth.W, 200), rng.uniform(0, synth.CY, 200)])
    car_xy = np.column_stack([rng.uniform(-0.9, 0.9, 15), rng.uniform(-0.7, 0.7, 15)])
    for k in range(n_frames):
        t = k / FPS
        z = z0_m - speed_mps * t
        uv = np.column_stack([synth.CX + synth.F_PX * car_xy[:, 0] / z, synth.CY + synth.F_PX * car_xy[:, 1] / z])
        uv += rng.normal(0, 0.3, uv.shape)
        depth = np.full((synth.H, synth.W), synth.WALL_M, np.float32)
        x0, x1 = int(synth.CX - 0.9 * synth.F_PX / z), int(synth.CX + 0.9 * synth.F_PX / z)
        y0, y1 = int(synth.CY - 0.7 * synth.F_PX / z), int(synth.CY + 0.7 * synth.F_PX / z)
        depth[y0:y1, x0:x1] = z
        p = np.concatenate([bg, uv]).astype(np.float32)
        zs = np.concatenate([np.full(len(bg), synth.WALL_M), z * (1 + 0.1 * rng.standard_normal(len(uv)))])
        moving = np.r_[np.zeros(len(bg), bool), np.ones(len(uv), bool)]
        motion = MotionEstimate(p, np.arange(len(p), dtype=np.int64), zs.astype(np.float32),
                                np.where(moving, 5.0, 0.5).astype(np.float32),
                                np.where(moving, 0.95, 0.05).astype(np.float32), moving,
                                np.eye(3), np.zeros(3), "stereo6dof")
        yield t, motion, synth.depth_map(depth)


def test_far_closing_car_is_approaching_sooner_with_its_expansion(rng):
    def rates(params, seed):
        trk = ObjectTracker(synth.rig(), params, seed=1)
        out = []
        for t, motion, depth in closing_car_frames(np.random.default_rng(seed), 10):
            trk.update(motion, depth, t)
            out.append([(trk.tracker.range_rate_mps(tr)) for tr in trk.tracker.tracks if tr.confirmed])
        return [r[0] for r in out[4:] if r]

    looming = np.concatenate([rates(ObjectParams(), s) for s in range(4)])
    ranges_only = np.concatenate([rates(ObjectParams(expansion_frames=0), s) for s in range(4)])
    assert len(looming) == len(ranges_only) > 10
    assert np.median(np.abs(looming + 4.0)) < 0.7
    assert np.median(np.abs(looming + 4.0)) < 0.5 * np.median(np.abs(ranges_only + 4.0))


def test_expansion_ratio_of_many_points_uses_a_bounded_subset(rng):
    then = rng.uniform(0, 200, (300, 2))
    now = similarity(then, 1.05, 0.0, (2.0, 1.0)) + rng.normal(0, 0.3, then.shape)
    e, sigma = expansion_ratio(now, then, ObjectParams(expansion_max_points=40))
    assert abs(e - 1.05) < 3 * sigma
    assert sigma > expansion_ratio(now, then, ObjectParams(expansion_max_points=300))[1]
