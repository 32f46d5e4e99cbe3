"""FrameProcessor end to end on sim frames the clip tests do not cover."""

from __future__ import annotations

from casnav.pipeline.process import FrameProcessor
from casnav.sim.params import SimParams
from casnav.sim.render import render_scenario


def test_auto_exposure_on_a_still_street_raises_no_object():
    """Standing still, head turning, while the exposure swings +-10 % over 2 s (an auto-exposure
    hunting): without the KLT's exposure compensation this scene raised three false-alarm events
    (MotionParams.exposure_*); with it, nothing is reported and the change is measured."""
    clip = render_scenario("static_stand", 101, 320, 240, 15.0, 4.0,
                           SimParams(exposure_wave_amp=0.1, exposure_wave_period_s=2.0))
    proc = FrameProcessor(clip.rig)
    gains, true = [], []
    try:
        for i, frame in enumerate(clip.frames()):
            r = proc.process(frame)
            assert not r.objects, f"frame {i}: {[o.to_json() for o in r.objects]}"
            if i:
                gains.append(proc.motion.klt.exposure_gain)
                true.append(clip.exposure_gain(frame.t_s - 1 / clip.fps) / clip.exposure_gain(frame.t_s))
    finally:
        proc.close()
    err = [abs(g - t) for g, t in zip(gains, true)]
    assert None not in gains and max(err) < 0.005 and sorted(err)[len(err) // 2] < 0.002
