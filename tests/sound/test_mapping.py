"""Mapping: azimuth sign/monotonicity, pulse rate vs distance, <= 3 sources, hysteresis, silence."""

import math

import numpy as np
import pytest

from casnav.rig import Rig
from casnav.sound.mapping import SoundMapper, box_azimuth_elevation_rad
from casnav.sound.params import SoundParams
from casnav.types import TrackedObject

RIG = Rig.from_rectified(f_px=400.0, cx=320.0, cy=240.0, baseline_m=0.075, width=640, height=480)


def obj(oid=1, u=320, depth=4.0, approaching=True, ttc=None, score=0.9, vel=(0.0, 0.0, -1.0), w=40):
    box = (u - w // 2, 220, u + w // 2, 260)
    return TrackedObject(oid, box, depth, (0.0, 0.0, depth), vel, approaching, ttc, score)


def test_azimuth_sign_and_monotonic():
    us = np.arange(20, 640, 20)
    az = [SoundMapper(RIG).update([obj(u=int(u))], 0.0).sources[0].azimuth_rad for u in us]
    assert np.all(np.diff(az) > 0)  # left of the image -> more negative
    centre = SoundMapper(RIG).update([obj(u=320)], 0.0).sources[0].azimuth_rad
    assert centre == pytest.approx(math.atan2(-0.5, 400.0))  # pixel centres: (300 + 339) / 2 = 319.5
    assert az[0] < 0 < az[-1]
    # and exactly the pinhole angle
    a, e = box_azimuth_elevation_rad((100, 100, 141, 141), 400.0, 320.0, 240.0)
    assert a == pytest.approx(math.atan2(120 - 320, 400)) and e == pytest.approx(math.atan2(240 - 120, 400))


def test_pulse_rate_monotonic_in_distance_and_loudness():
    p = SoundParams()
    depths = np.linspace(p.near_depth_m, p.far_depth_m, 15)
    srcs = [SoundMapper(RIG).update([obj(depth=float(d))], 0.0).sources[0] for d in depths]
    rates = np.array([s.pulse_rate_hz for s in srcs])
    assert np.all(np.diff(rates) < 0)
    assert rates[0] == pytest.approx(p.rate_near_hz) and rates[-1] == pytest.approx(p.rate_far_hz)
    assert np.all(np.diff([s.gain for s in srcs]) < 0)
    assert np.all(np.diff([s.pitch_hz for s in srcs]) < 0)


def test_at_most_max_sources_top_ranked_in_order():
    objs = [obj(oid=i, u=50 + 60 * i, depth=2.0 + 0.3 * i) for i in range(7)]
    scene = SoundMapper(RIG).update(objs, 0.0)
    assert [s.id for s in scene.sources] == [0, 1, 2]
    p = SoundParams(max_sources=2)
    assert len(SoundMapper(RIG, p).update(objs, 0.0).sources) == 2


def test_silence_when_no_hazard():
    m = SoundMapper(RIG)
    assert m.update([], 0.0).silent
    assert m.update([obj(depth=30.0)], 0.1).silent  # too far
    assert m.update([obj(score=0.1)], 0.2).silent  # not confident
    assert m.update([obj(depth=float("nan"))], 0.3).silent


def test_depth_hysteresis_does_not_flicker():
    p = SoundParams()
    m = SoundMapper(RIG, p)
    mid = 0.5 * (p.hazard_on_depth_m + p.hazard_off_depth_m)
    assert m.update([obj(depth=mid)], 0.0).silent  # not yet on
    assert not m.update([obj(depth=p.hazard_on_depth_m - 0.1)], 0.1).silent  # on
    # jitter around the on threshold, still below off: stays on every frame
    for k, d in enumerate([mid, p.hazard_on_depth_m + 0.2, mid, p.hazard_off_depth_m - 0.05]):
        assert not m.update([obj(depth=d)], 0.2 + 0.1 * k).silent
    assert m.update([obj(depth=p.hazard_off_depth_m + 0.1)], 1.0).silent  # off
    assert m.update([obj(depth=mid)], 1.1).silent  # and needs the on threshold again


def test_hold_bridges_dropouts_then_releases():
    p = SoundParams(hold_s=0.3)
    m = SoundMapper(RIG, p)
    assert m.update([obj(depth=3.0)], 0.0).sources[0].id == 1
    assert m.update([], 0.2).sources[0].id == 1  # one missed detection: keeps sounding
    assert m.update([], 0.35).silent  # gone longer than hold_s


def test_rank_stickiness_avoids_swapping_third_and_fourth():
    m = SoundMapper(RIG)
    a = [obj(oid=i, u=100 + 100 * i, depth=3.0) for i in range(4)]
    assert [s.id for s in m.update(a, 0.0).sources] == [0, 1, 2]
    swapped = [a[0], a[1], a[3], a[2]]  # object 3 overtakes 2 by one rank: 2 keeps its slot
    assert [s.id for s in m.update(swapped, 0.1).sources] == [0, 1, 2]


def test_urgent_cue_distinct_with_ttc_hysteresis():
    p = SoundParams()
    m = SoundMapper(RIG, p)
    calm = m.update([obj(depth=4.0, ttc=p.urgent_off_ttc_s + 1)], 0.0).sources[0]
    urgent = m.update([obj(depth=4.0, ttc=p.urgent_on_ttc_s - 0.5)], 0.1).sources[0]
    assert not calm.urgent and urgent.urgent
    assert urgent.pulse_rate_hz > calm.pulse_rate_hz and urgent.pitch_hz > calm.pitch_hz
    assert urgent.brightness > 0 == calm.brightness and urgent.pulse_s < calm.pulse_s
    mid = 0.5 * (p.urgent_on_ttc_s + p.urgent_off_ttc_s)
    assert m.update([obj(depth=4.0, ttc=mid)], 0.2).sources[0].urgent  # stays urgent
    assert not m.update([obj(depth=4.0, ttc=p.urgent_off_ttc_s + 0.1)], 0.3).sources[0].urgent
    assert not m.update([obj(depth=4.0, ttc=mid)], 0.4).sources[0].urgent
    # urgency overrides the distance gate: a fast car beyond hazard_on_depth_m
    far_fast = SoundMapper(RIG, p).update([obj(depth=p.hazard_off_depth_m + 5, ttc=2.0)], 0.0)
    assert far_fast.sources and far_fast.sources[0].urgent


def test_receding_quieter_or_silent():
    near = dict(depth=3.0)
    app = SoundMapper(RIG).update([obj(**near)], 0.0).sources[0]
    rec = SoundMapper(RIG).update([obj(approaching=False, vel=(0, 0, 1.0), **near)], 0.0).sources[0]
    unknown = SoundMapper(RIG).update([obj(approaching=False, vel=None, **near)], 0.0).sources[0]
    assert rec.gain == pytest.approx(app.gain * SoundParams().receding_gain)
    assert unknown.gain == pytest.approx(app.gain)  # too new to know: not quietened
    silent = SoundMapper(RIG, SoundParams(receding_gain=0.0))
    assert silent.update([obj(approaching=False, vel=(0, 0, 1.0), **near)], 0.0).silent


def test_bad_params_rejected():
    with pytest.raises(ValueError, match="hazard_off_depth_m"):
        SoundMapper(RIG, SoundParams(hazard_on_depth_m=5.0, hazard_off_depth_m=4.0))


@pytest.mark.parametrize("changes,words", [
    ({"sample_rate_hz": 0}, "sample_rate_hz"), ({"blocksize_frames": 0}, "blocksize_frames"),
    ({"max_sources": 0}, "max_sources"), ({"n_voices": 0}, "n_voices"), ({"ramp_s": 0.0}, "ramp_s"),
    ({"urgent_on_ttc_s": 5.0}, "urgent_off_ttc_s"), ({"near_depth_m": 9.0}, "far_depth_m"),
])
def test_sound_params_refuse_unusable_values(changes, words):
    with pytest.raises(ValueError, match=words):
        SoundParams(**changes)
