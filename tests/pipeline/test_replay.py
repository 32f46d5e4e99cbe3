"""Replay writes the spec's outputs, and the same frames give the same detections every time."""

import json
import wave

import cv2
import numpy as np
import pytest

from casnav.pipeline.replay import replay_clip
from casnav.sim import write_scenario

FPS = 15.0
SECONDS = 1.4


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    return write_scenario("crossing", tmp_path_factory.mktemp("clip") / "crossing", seed=3,
                          width=320, height=240, fps=FPS, seconds=SECONDS)


@pytest.fixture(scope="module")
def replayed(clip, tmp_path_factory):
    return replay_clip(clip, tmp_path_factory.mktemp("out") / "a")


def _lines(out):
    return [json.loads(s) for s in (out / "detections.jsonl").read_text().splitlines()]


def test_detections_follow_the_spec(clip, replayed):
    lines = _lines(replayed)
    n = int(round(FPS * SECONDS))
    assert [d["frame"] for d in lines] == list(range(n))
    stamps = [float(s.split(",")[1]) for s in (clip / "timestamps.csv").read_text().splitlines()[1:]]
    assert [d["t_s"] for d in lines] == pytest.approx(stamps, abs=2e-6)
    for d in lines:
        assert set(d) == {"frame", "t_s", "latency_ms", "objects", "nearest"}
        assert d["latency_ms"] > 0
        ids = [o["id"] for o in d["objects"]]
        assert d["nearest"] is None or d["nearest"] in ids
        assert (d["nearest"] is None) == (not ids)
        for o in d["objects"]:
            assert set(o) == {"id", "box", "depth_m", "position_m", "velocity_mps", "approaching",
                              "ttc_s", "score"}
            x0, y0, x1, y1 = o["box"]
            assert 0 <= x0 < x1 <= 320 and 0 <= y0 < y1 <= 240
            assert o["depth_m"] > 0 and len(o["position_m"]) == 3
            assert o["velocity_mps"] is None or len(o["velocity_mps"]) == 3
            assert o["ttc_s"] is None or (o["approaching"] and o["ttc_s"] > 0)
            assert 0 <= o["score"] <= 1


def test_masks_video_sound_and_summary(replayed):
    lines = _lines(replayed)
    for d in lines:
        m = cv2.imread(str(replayed / "masks" / f"{d['frame']:06d}.png"), cv2.IMREAD_UNCHANGED)
        assert m.dtype == np.uint16 and m.shape == (240, 320)
        assert set(np.unique(m)) - {0} <= {o["id"] for o in d["objects"]}
    cap = cv2.VideoCapture(str(replayed / "annotated.mp4"))
    frames = 0
    while cap.read()[0]:
        frames += 1
    assert frames == len(lines)
    with wave.open(str(replayed / "sound.wav")) as w:
        assert w.getnchannels() == 2 and w.getsampwidth() == 2
        assert w.getnframes() == pytest.approx(SECONDS * w.getframerate(), abs=2)
    s = json.loads((replayed / "summary.json").read_text())
    assert s["frames"] == len(lines) and s["dropped"] == 0
    assert {"depth", "klt", "motion", "objects", "total"} <= set(s["stage_ms"])
    assert s["view_events"] == [] and s["view_blocked_s"] == 0.0  # (the camera saw all along)


def test_replay_is_deterministic(clip, replayed, tmp_path):
    again = replay_clip(clip, tmp_path / "b", video=False, sound=False)
    strip = [{k: v for k, v in d.items() if k != "latency_ms"} for d in _lines(replayed)]
    assert strip == [{k: v for k, v in d.items() if k != "latency_ms"} for d in _lines(again)]
    for d in _lines(again):
        a = cv2.imread(str(replayed / "masks" / f"{d['frame']:06d}.png"), cv2.IMREAD_UNCHANGED)
        b = cv2.imread(str(again / "masks" / f"{d['frame']:06d}.png"), cv2.IMREAD_UNCHANGED)
        assert np.array_equal(a, b)


def test_empty_or_missing_clip_is_a_clear_error(tmp_path):
    from casnav.errors import CasnavError

    with pytest.raises(CasnavError, match="nope"):
        replay_clip(tmp_path / "nope", tmp_path / "out")


def test_a_clip_faster_than_the_analysis_rate_is_thinned(tmp_path):
    """A 30 fps clip is analysed on every other frame (MotionParams.analysis_fps 15): those frames
    get the detections a processor fed only them gives (skipped frames leave no trace), the video
    keeps every frame, and analysis_fps 0 analyses them all."""
    from dataclasses import replace

    from casnav.config import Config
    from casnav.io.clip import open_clip
    from casnav.pipeline.process import FrameProcessor

    fast = write_scenario("crossing", tmp_path / "fast", seed=3, width=320, height=240, fps=30.0, seconds=0.8)
    out = replay_clip(fast, tmp_path / "out", sound=False)
    lines = _lines(out)
    assert [d["frame"] for d in lines] == list(range(0, 24, 2))
    assert sorted(p.name for p in (out / "masks").iterdir()) == [f"{k:06d}.png" for k in range(0, 24, 2)]
    cap = cv2.VideoCapture(str(out / "annotated.mp4"))
    frames = 0
    while cap.read()[0]:
        frames += 1
    assert frames == 24
    s = json.loads((out / "summary.json").read_text())
    assert (s["frames"], s["frames_read"], s["skipped"]) == (12, 24, 12)
    assert s["analysis_fps"] == pytest.approx(15.0)

    clip = open_clip(fast)
    proc = FrameProcessor(clip.rig)
    try:
        alone = [proc.process(clip.frame(k)).to_json() for k in range(0, 24, 2)]
    finally:
        proc.close()
    strip = [{k: v for k, v in d.items() if k != "latency_ms"} for d in lines]
    assert strip == [{k: v for k, v in d.items() if k != "latency_ms"} for d in alone]
    assert any(d["objects"] for d in lines[6:])  # (the crossing is found: the comparison is not empty)

    cfg = Config()
    every = replay_clip(fast, tmp_path / "every", replace(cfg, motion=replace(cfg.motion, analysis_fps=0.0)),
                        video=False, sound=False, masks=False)
    assert [d["frame"] for d in _lines(every)] == list(range(24))


def test_a_clip_with_the_lens_covered_says_so_in_summary_video_and_sound(tmp_path, capsys):
    """Frames 6-17 of a 15 fps clip covered (0.8 s): the summary has the view_blocked and
    view_clear events and the time between, the sound track has the status notes there, the
    video its banner; ``casnav replay`` prints the events."""
    from dataclasses import replace

    from casnav.commands.replay import print_summary
    from casnav.io.clip import ClipWriter, open_clip
    from casnav.sound.params import SoundParams
    from casnav.sound.status import render_status
    from casnav.sources.faults import Cover, covered_frame

    src = open_clip(write_scenario("crossing", tmp_path / "clear", seed=3, width=320, height=240, fps=FPS,
                                   seconds=2.0))
    cover, rng = Cover(6, 12), np.random.default_rng(0)
    with ClipWriter(tmp_path / "covered", FPS, src.rig, rectified=True) as w:
        for f in src:
            w.write(covered_frame(replace(f, gt=None), cover, rng) if 6 <= f.index < 18 else replace(f, gt=None))
    out = replay_clip(tmp_path / "covered", tmp_path / "out")
    s = json.loads((out / "summary.json").read_text())
    (t_b, e_b), (t_c, e_c) = s["view_events"]
    assert (e_b, e_c) == ("view_blocked", "view_clear")
    assert t_b == pytest.approx((6 + 8) / FPS, abs=1e-3) and 18 / FPS < t_c <= 22 / FPS + 1e-3
    assert s["view_blocked_s"] == pytest.approx(t_c - t_b, abs=2e-3)
    assert len(_lines(out)) == 30  # every frame still has its detections line

    with wave.open(str(out / "sound.wav")) as w:
        rate = w.getframerate()
        pcm = np.frombuffer(w.readframes(w.getnframes()), np.int16).reshape(-1, 2)[:, 0].astype(np.float64)
    p = SoundParams()
    for t_e, name in s["view_events"]:
        tpl = render_status(name, rate, p).astype(np.float64)
        k = int(t_e * rate)
        seg = pcm[k: k + len(tpl) + rate // 5]
        other = "view_clear" if name == "view_blocked" else "view_blocked"
        tpl2 = render_status(other, rate, p).astype(np.float64)
        assert np.abs(seg).max() > 0.1 * 32767 * np.abs(tpl).max()
        assert np.max(np.correlate(seg, tpl, "valid")) > np.max(np.correlate(seg, tpl2, "valid"))  # its own notes

    cap = cv2.VideoCapture(str(out / "annotated.mp4"))
    tops = []
    while True:
        ok, img = cap.read()
        if not ok:
            break
        tops.append(img[:30, :200].astype(np.float64))
    banner = [k for k, top in enumerate(tops) if (np.abs(top - (0, 140, 255)).sum(axis=2) < 120).sum() > 30]
    first, last = round(t_b * FPS), round(t_c * FPS)
    assert banner == list(range(first, last)), (banner, first, last)

    print_summary(out)
    printed = capsys.readouterr().out
    assert "view blocked (the camera sees nothing" in printed and "view clear" in printed


def test_an_unsynchronised_clip_is_corrected_and_said(replayed, tmp_path, capsys):
    """A clip whose right camera ran 8 ms late (right_timestamps.csv): the summary and the
    printout say so (the correction itself: tests/stereo/test_desync.py). A synchronised clip's
    summary has no such entry."""
    from dataclasses import replace

    from casnav.commands.replay import print_summary
    from casnav.sim.params import SimParams

    assert json.loads((replayed / "summary.json").read_text())["right_offset_ms"] is None
    clip = write_scenario("static_stand", tmp_path / "late", seed=3, width=160, height=120, fps=FPS, seconds=1.0,
                          params=replace(SimParams(), right_time_offset_s=0.008))
    assert (clip / "right_timestamps.csv").is_file()
    out = replay_clip(clip, tmp_path / "out", masks=False, video=False, sound=False)
    s = json.loads((out / "summary.json").read_text())
    assert s["right_offset_ms"] == {"median": pytest.approx(8.0), "max": pytest.approx(8.0)}
    print_summary(out)
    assert "unsynchronised cameras: the right image came up to 8.0 ms after the left" in capsys.readouterr().out
