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


def test_a_covered_camera_is_said_to_see_nothing_and_then_to_see_again():
    """A hand over the lenses for 1.5 s (uniform grey with the sensor's noise, as
    ``casnav.sources.faults.Cover`` makes it): frames keep coming but nothing can be judged, so
    the processor says "view_blocked" once the cover has lasted ``view_blocked_after_s`` and
    "view_clear" soon after it is lifted; no object is reported meanwhile, and the clip raises
    no other status (seeing, it judges 128 points or more a frame: MotionParams.view_*)."""
    import numpy as np

    from casnav.motion.params import MotionParams
    from casnav.sources.faults import Cover, covered_frame

    p = MotionParams()
    fps, cover = 15.0, Cover(at=12, frames=22)
    clip = render_scenario("crossing", 102, 320, 240, fps, 3.4)
    rng = np.random.default_rng(1)
    proc = FrameProcessor(clip.rig)
    events, blocked = [], []
    try:
        for i, frame in enumerate(clip.frames()):
            if cover.at <= i < cover.at + cover.frames:
                frame = covered_frame(frame, cover, rng)
            r = proc.process(frame)
            if r.status is not None:
                events.append((i, r.status))
            if r.view_blocked:
                blocked.append(i)
                assert not r.objects and r.nearest is None, f"frame {i}: an object reported while blind"
                assert r.mask is None or not r.mask.any()
    finally:
        proc.close()
    assert [e for _, e in events] == ["view_blocked", "view_clear"], events
    (k_blocked, _), (k_clear, _) = events
    assert k_blocked == cover.at + int(np.ceil(p.view_blocked_after_s * fps)), events
    lifted = cover.at + cover.frames
    # the first uncovered frame has only new tracks; the next ones are judged again
    assert lifted < k_clear <= lifted + 1 + int(np.ceil(p.view_clear_after_s * fps)), events
    assert blocked == list(range(k_blocked, k_clear))


def test_a_noisier_camera_gets_a_wider_tracker_noise_instead_of_false_objects():
    """The crossing of seed 102 with 4 DN of sensor noise instead of the sim's 2 (a dim street
    at a higher gain): LK errs more in the weaker corners, and with the tracker noise of a clean
    image they looked like movers (37 true and 10 false reports in 60 frames when this test was
    written; 45 / 11 since session 30's thin-structure judgement; 41 / 1 since tracks born on a
    depth edge are judged from a later frame off it, ``clean_reference``, and 41 / 5 without it).
    Scaled by the measured noise (MotionParams.sigma_track_ref_noise_dn), the clip scores as at
    2 DN (44 / 0; 45 / 0)."""
    from dataclasses import replace

    from casnav.config import Config
    from casnav.motion.klt import flat_noise_sigma
    from casnav.objects.tracking import box_iou

    clip = render_scenario("crossing", 102, 320, 240, 15.0, 4.0, SimParams(noise_sigma_dn=4.0))
    frames = list(clip.frames())
    assert 3.6 < flat_noise_sigma(frames[0].left) < 4.4

    def reports(config):
        proc = FrameProcessor(clip.rig, config)
        tp = fp = 0
        try:
            for frame in frames:
                gt = [g for g in frame.gt.objects if g.moving and g.visible_px > 50]
                for o in proc.process(frame).objects:
                    if max([box_iou(o.box, g.box) for g in gt] or [0.0]) >= 0.3:
                        tp += 1
                    else:
                        fp += 1
        finally:
            proc.close()
        return tp, fp

    cfg = Config()
    tp, fp = reports(cfg)
    assert tp >= 40 and fp == 0, (tp, fp)
    tp0, fp0 = reports(replace(cfg, motion=replace(cfg.motion, sigma_track_ref_noise_dn=0.0)))
    assert fp0 > fp and tp0 < tp, (tp0, fp0)
    # without the clean reference frames as well, the false objects are many
    tp1, fp1 = reports(replace(cfg, motion=replace(cfg.motion, sigma_track_ref_noise_dn=0.0, clean_reference=False)))
    assert fp1 >= 5 and tp1 < tp, (tp1, fp1)


def test_a_static_walk_past_thin_poles_raises_no_object():
    """The planar renderer's static walk of development seed 314 (kerb poles 5-9 px wide in front
    of façades 40-50 m away): every KLT window beside a pole mixes both surfaces, and judged with
    the pole's disparity alone those façade tracks raised a pole-shaped object from frame 28 on.
    Judged by the best disparity between the two sides (MotionParams.thin_edge_interval_steps),
    the walk is silent."""
    from dataclasses import replace
    from itertools import islice

    from casnav.config import Config
    from casnav.sim.planar import render_planar

    clip = render_planar("static_walk", seed=314, width=320, height=240, fps=15.0, seconds=4.0)
    frames = list(islice(clip.frames(), 39))

    def frames_with_objects(config):
        proc = FrameProcessor(clip.rig, config, seed=0)
        try:
            return [i for i, frame in enumerate(frames) if proc.process(frame).objects]
        finally:
            proc.close()

    cfg = Config()
    assert frames_with_objects(cfg) == []
    without = frames_with_objects(replace(cfg, motion=replace(cfg.motion, thin_edge_interval_steps=0)))
    assert len(without) >= 5, without
