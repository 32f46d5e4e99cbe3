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
