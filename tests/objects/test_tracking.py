import pytest
import numpy as np

from casnav.objects.params import ObjectParams
from casnav.objects.tracking import Detection, MultiObjectTracker

F, CX, CY, B = 220.0, 160.0, 120.0, 0.075
DT = 1 / 15


def detection(trk, z, x=0.0, sigma_d_px=0.1):
    u = CX + F * x / z
    h = 1.8 * F / z
    w = 0.6 * F / z
    box = (u - w / 2, CY - h / 2, u + w / 2, CY + h / 2)
    return Detection(box, z, trk.backproject(u, CY, z), z * z * sigma_d_px / (F * B), 1.0)


def run(ranges, ego_t_noise_m, rng):
    trk = MultiObjectTracker(F, CX, CY, B, ObjectParams())
    out = []
    for k, z in enumerate(ranges):
        # the wearer walks forward at 1.3 m/s; its translation estimate is noisy
        t = np.array([0.0, 0.0, -1.3 * DT]) + rng.normal(0, ego_t_noise_m, 3)
        reported = trk.step([detection(trk, z)], np.eye(3), t if k else None, k * DT)
        out.append([(trk.range_rate_mps(tr), trk.approach(tr)) for tr in reported])
    return out


def test_range_rate_from_ranges_not_from_noisy_ego_motion(rng):
    # a walker ahead at the wearer's pace (constant range) while the ego translation is noisy
    # (5 cm per frame, i.e. 0.75 m/s): neither approaching nor receding
    out = run(np.full(30, 5.0), 0.05, rng)
    late = [r for frame in out[10:] for r in frame]
    assert len(late) == 20
    assert all(abs(rate) < 0.2 and not appr for rate, (appr, _) in late)


def test_closing_object_is_approaching_with_its_time_to_contact(rng):
    ranges = 12.0 - 3.0 * DT * np.arange(30)  # closing at 3 m/s
    out = run(ranges, 0.05, rng)
    rate, (appr, ttc) = out[-1][0]
    assert appr and abs(rate + 3.0) < 0.5
    assert abs(ttc - ranges[-1] / 3.0) < 0.2 * ranges[-1] / 3.0


def _flags(ranges, jitter_m, rng, params=ObjectParams()):
    """Per frame: whether the one reported track is approaching; the detections' ranges jitter by
    ``jitter_m`` (a mask's median depth moves with the mask: ~2x the stereo sigma it claims)."""
    trk = MultiObjectTracker(F, CX, CY, B, params)
    out = []
    for k, z in enumerate(ranges):
        reported = trk.step([detection(trk, z + rng.normal(0, jitter_m))], np.eye(3), np.zeros(3), k * DT)
        out.append(bool(reported) and trk.approach(reported[0])[0])
    return np.array(out)


def test_slow_walker_ahead_is_rarely_called_approaching_yet_a_sudden_approach_is_flagged_soon(rng):
    # 0.1 m/s closing (a person slowly walking ahead, the wearer catching up) is below the 0.3 m/s
    # threshold: with the range filter's process noise at 1 m/s^2 the estimate crossed it in ~10 %
    # of the frames here, at 2 m/s^2 (the 3-D filter's) in 13-15 %
    def slow_share(params):
        ranges = 5.0 - 0.1 * DT * np.arange(60)
        return np.concatenate([_flags(ranges, 0.25, rng, params)[15:] for _ in range(40)]).mean()

    slow = slow_share(ObjectParams())
    assert slow < 0.15, slow
    loose = slow_share(ObjectParams(range_accel_sigma_mps2=2.0))
    assert loose > 1.15 * slow, (slow, loose)
    # standing still for 2 s, then closing at 3 m/s: flagged within 0.4 s in most runs
    lags, still = [], []
    for _ in range(20):
        z = np.concatenate([np.full(30, 10.0), 10.0 - 3.0 * DT * np.arange(1, 31)])
        f = _flags(z, 0.25, rng)
        still.append(f[15:30])
        lags.append((np.argmax(f[30:]) + 1) * DT if f[30:].any() else np.inf)
    assert np.median(lags) <= 0.4, lags
    assert np.concatenate(still).mean() < 0.15



F640, CX640, CY640 = 440.0, 320.0, 200.0  # an OAK-D-like rig at 640x400 (B as above)


def _person_at(trk, z):
    """Detection of a person standing at depth z, straight ahead (640x400 rig)."""
    h, w = 1.8 * F640 / z, 0.6 * F640 / z
    box = (CX640 - w / 2, CY640 - h / 2, CX640 + w / 2, CY640 + h / 2)
    return Detection(box, z, trk.backproject(CX640, CY640, z), z * z * 0.1 / (F640 * B), 1.0)


def _jump_run(params, depths_m):
    """Per frame: the reported ids and (id, hits, z) of every track, for a still person detected
    at the given depths (static camera)."""
    trk = MultiObjectTracker(F640, CX640, CY640, B, params)
    out = []
    for k, z in enumerate(depths_m):
        reported = trk.step([_person_at(trk, z)], np.eye(3), np.zeros(3), k * DT)
        out.append(([tr.id for tr in reported], [(tr.id, tr.hits, float(tr.x[2])) for tr in trk.tracks]))
    return out


def test_a_depth_jump_beyond_the_gate_keeps_a_young_track_alive_without_confirming_it():
    # a person at 7 m whose mask's median depth jumps to 9 m in the second frame (inside the
    # depth-ratio gate; the stereo sigma claims 0.15 m), then returns
    depths = [7.0, 9.0, 7.0, 7.0, 7.0, 7.0]
    p = ObjectParams()
    trk = MultiObjectTracker(F640, CX640, CY640, B, p)
    trk.step([_person_at(trk, 7.0)], np.eye(3), np.zeros(3), 0.0)
    tr = trk.tracks[0]
    trk._predict(tr, np.eye(3), np.zeros(3), DT)
    assert p.gate_sigmas < trk.mahalanobis(tr, _person_at(trk, 9.0)) <= p.robust_gate_sigmas  # (the case)

    robust = _jump_run(p, depths)
    assert [tracks for _, tracks in robust if len(tracks) != 1] == []
    assert [t[0][:2] for _, t in robust] == [(1, 1), (1, 1), (1, 2), (1, 3), (1, 4), (1, 5)]
    assert [ids for ids, _ in robust] == [[], [], [], [1], [1], [1]]  # the outlier is no hit
    # bounded influence: the down-weighted outlier pulled the estimate less than halfway to it
    assert 7.0 < robust[1][1][0][2] < 8.0

    plain = _jump_run(ObjectParams(robust_gate_sigmas=0.0), depths)
    assert [t[0][0] for _, t in plain] == [1, 2, 3, 3, 3, 3]  # dropped and restarted at the jump, and back
    assert plain[1][1][0][2] == 9.0 and [ids for ids, _ in plain][3] == []


def test_a_detection_beyond_the_robust_gate_starts_a_new_track():
    out = _jump_run(ObjectParams(robust_gate_sigmas=6.0), [7.0, 9.5, 9.5])  # ~7 sigmas off
    assert [t[0][0] for _, t in out] == [1, 2, 2]


def test_robust_gate_parameter_is_checked():
    with pytest.raises(ValueError, match="robust_gate_sigmas"):
        ObjectParams(gate_sigmas=4.0, robust_gate_sigmas=3.0)
    ObjectParams(robust_gate_sigmas=0.0)  # off


def _far_run(measured_rate_of_range, true_closing_mps, params, rng, z0=16.5, frames=24):
    """A car ahead of a wearer walking at 1.3 m/s, closing on the wearer at ``true_closing_mps``.
    The depth of each detection drifts at ``measured_rate_of_range`` m/s plus 0.3 m noise (a far
    object's stereo depth: at 16 m, 320 px wide, a 0.1 px disparity bias is 1.6 m and it holds for
    many frames); its range rate from the image expansion is the true one plus 0.8 m/s noise.
    Per frame: (reported?, the track's velocity (3,) or None)."""
    trk = MultiObjectTracker(F, CX, CY, B, params)
    out = []
    for k in range(frames):
        z = z0 + measured_rate_of_range * DT * k + rng.normal(0, 0.3)
        d = detection(trk, z)
        d = Detection(d.box, d.depth_m, d.position_m, d.sigma_depth_m, d.score,
                      -true_closing_mps + rng.normal(0, 0.8), 0.8)
        reported = trk.step([d], np.eye(3), np.array([0.0, 0.0, -1.3 * DT]) if k else None, k * DT)
        out.append((bool(reported), trk.tracks[0].x[3:].copy() if trk.tracks else None))
    return out


def test_the_looming_rate_gives_a_far_cars_velocity_that_its_stereo_depth_cannot(rng):
    # the car closes at 3.9 m/s (2.6 m/s over the ground) but its depth says 1.3 m/s, the
    # wearer's own pace: by depth alone it stands still and is not reported
    seeds = rng.integers(0, 2**31, 5)
    for s in seeds:
        fused = _far_run(-1.3, 3.9, ObjectParams(), np.random.default_rng(s))
        alone = _far_run(-1.3, 3.9, ObjectParams(velocity_from_expansion=False), np.random.default_rng(s))
        assert all(rep for rep, _ in fused[6:])
        assert fused[-1][1][2] < -1.3  # closing over the ground
        assert sum(rep for rep, _ in alone[6:]) <= 6  # (judged static most of the time)


def test_the_looming_rate_keeps_a_static_object_static(rng):
    # a bollard the wearer walks towards: depth and looming both say 1.3 m/s closing. Its noisy
    # depths alone make it look like it moves in some frames; the looming rate makes that rarer
    fused, alone = [], []
    for s in rng.integers(0, 2**31, 10):
        out = _far_run(-1.3, 1.3, ObjectParams(), np.random.default_rng(s), z0=8.0)
        fused.append(sum(rep for rep, _ in out[6:]))
        assert np.linalg.norm(out[-1][1]) < 0.4
        out = _far_run(-1.3, 1.3, ObjectParams(velocity_from_expansion=False), np.random.default_rng(s), z0=8.0)
        alone.append(sum(rep for rep, _ in out[6:]))
    assert max(fused) <= 4 and 2 * sum(fused) <= sum(alone)


def test_the_range_rate_measurement_is_exact_for_a_true_state_under_rotation(rng):
    # an object at X_prev with ground velocity v, the camera turning and moving: a measurement of
    # its true range rate leaves the true state where it is (zero innovation)
    trk = MultiObjectTracker(F, CX, CY, B, ObjectParams())
    a = 0.05
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    t = np.array([0.02, -0.01, -0.09])
    X_prev, v_prev = np.array([1.5, 0.3, 9.0]), np.array([0.4, 0.0, -2.0])
    X = R @ (X_prev + v_prev * DT) + t
    v = R @ v_prev
    true_rate = (np.linalg.norm(X) - np.linalg.norm(X_prev)) / DT
    tr = trk._new_track(detection(trk, 9.0))
    tr.x = np.concatenate([X, v])
    P0 = tr.P.copy()
    trk._measure_range_rate(tr, true_rate, 0.25, t, DT)
    assert np.allclose(tr.x, np.concatenate([X, v]), atol=1e-9)
    assert np.trace(tr.P) < np.trace(P0)  # and it is information
