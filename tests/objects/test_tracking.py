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
