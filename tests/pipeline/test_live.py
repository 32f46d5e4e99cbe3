import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from casnav.errors import CasnavError
from casnav.pipeline.live import CAMERA_BACK, CAMERA_LOST, OVERLOAD, LivePipeline
from casnav.pipeline.params import LiveParams
from casnav.sources.faults import Corrupt, Disconnect, FaultySource, Stall
from tests.processes import stop_process
from tests.pipeline.live_fakes import (ListSource, RecordingAudio, SleepProcessor, TagMapper,
                                       TwoStageSleepProcessor, fake_objects, make_frames)


def test_every_frame_processed_in_order_when_fast_enough(tmp_path):
    frames = make_frames(30, fps=60)
    proc, audio = SleepProcessor(0.004), RecordingAudio()
    det = tmp_path / "detections.jsonl"
    # a 4-deep capture queue absorbs scheduling jitter on a loaded machine (the default keeps 1)
    live = LivePipeline(ListSource(frames, fps=60), proc, LiveParams(capture_queue_size=4), mapper=TagMapper(),
                        audio=audio, detections_path=det)
    stats = live.run(seconds=5)
    assert stats.frames_in == 30 and stats.frames_out == 30 and stats.dropped == 0
    assert proc.indices == list(range(30))
    assert [s[1] for s in audio.scenes] == [f.t_s for f in frames]
    # the detections are exactly what the stages produce for these frames
    lines = [json.loads(line) for line in det.read_text().splitlines()]
    assert [d["frame"] for d in lines] == list(range(30))
    for d, f in zip(lines, frames):
        assert d["objects"] == [o.to_json() for o in fake_objects(f)]
    lat = stats.latency_ms
    assert lat["count"] == 30 and 4.0 <= lat["p50"] <= lat["p95"] <= lat["max"]
    assert lat["p95"] < 100.0
    assert stats.detect_latency_ms["p50"] <= lat["p50"] + 1e-6
    assert stats.events == []


def test_a_camera_faster_than_the_analysis_rate_is_thinned_not_overloaded(tmp_path):
    """30 fps into a processor whose configuration analyses 15 (the default) and that needs 45 ms
    per frame: every other frame is skipped by design (counted apart from drops, outside the
    overload judgement), so the rest are all processed, in order, with no overload; a recording
    keeps every frame."""
    from casnav.config import Config
    from casnav.pipeline.recorder import Recorder

    class Configured(SleepProcessor):
        config = Config()

    frames = make_frames(40, fps=30.0)
    proc = Configured(0.045)
    rec = Recorder(tmp_path / "rec", 30.0, ListSource(frames).rig, fsync=False)
    live = LivePipeline(ListSource(frames, fps=30.0), proc, LiveParams(overload_window_frames=6),
                        recorder=rec, mapper=TagMapper(), audio=RecordingAudio())
    stats = live.run(seconds=10)
    assert stats.frames_in == 40 and stats.skipped == 20
    assert stats.frames_out == 20 and stats.dropped == 0, stats.to_json()
    assert proc.indices == list(range(0, 40, 2))
    assert OVERLOAD not in [e for _, e in stats.events]
    assert stats.to_json()["skipped"] == 20
    assert stats.recorder["frames_written"] == 40


@pytest.mark.parametrize("pipelined", [True, False])
def test_pipelined_stages_keep_up_where_their_sum_cannot(pipelined):
    """Depth 30 ms and motion 30 ms per frame, frames every 40 ms: run one after the other (60 ms)
    a third of the frames must be dropped; pipelined (depth of the next frame while this one
    finishes: 30 ms per frame) none need be, and every frame keeps its own depth, in order."""
    fps = 25.0
    proc = TwoStageSleepProcessor(0.03, 0.03)
    live = LivePipeline(ListSource(make_frames(50, fps), fps=fps), proc, LiveParams(pipelined=pipelined))
    stats = live.run(seconds=10)
    assert live.pipelined == pipelined
    assert stats.frames_in == 50 and stats.frames_out + stats.dropped == 50
    if pipelined:
        assert stats.dropped <= 2, stats.to_json()
        assert stats.latency_ms["p50"] < 2 * 60.0  # both stages plus at most one wait
    else:
        assert stats.dropped >= 10, stats.to_json()
    assert proc.indices == sorted(proc.indices)


def test_twice_too_fast_drops_are_counted_and_latency_bounded():
    fps, cost_s = 40.0, 0.05  # frames every 25 ms, processing takes 50 ms: 2x overload
    proc = SleepProcessor(cost_s)
    live = LivePipeline(ListSource(make_frames(60, fps), fps=fps), proc, LiveParams(overload_window_frames=6),
                        mapper=TagMapper(), audio=RecordingAudio())
    stats = live.run(seconds=10)
    assert stats.frames_in == 60
    assert stats.dropped >= 20                        # about half the frames cannot be processed
    assert stats.frames_out + stats.dropped == stats.frames_in
    assert stats.fps_out == pytest.approx(1 / cost_s, rel=0.3)
    # a frame waits at most one processing time in the queue, then is processed: bounded latency
    assert stats.latency_ms["max"] < 3 * cost_s * 1e3 + 50
    assert OVERLOAD in [e for _, e in stats.events]
    assert proc.indices == sorted(proc.indices)


def test_faults_give_status_events_and_recovery():
    frames = make_frames(120, fps=50)
    src = FaultySource(ListSource(frames, fps=50), [Disconnect(10, 0.3), Corrupt(25, "shape"),
                                                    Corrupt(26, "dtype"), Stall(40, 0.6)])
    audio = RecordingAudio()
    params = LiveParams(frame_timeout_s=0.3, reconnect_interval_s=0.05)
    proc = SleepProcessor(0.002)
    live = LivePipeline(src, proc, params, mapper=TagMapper(), audio=audio)
    stats = live.run(seconds=10)
    assert audio.events == [e for _, e in stats.events]  # each status event was sounded
    # (a loaded machine may add an overload/recovered pair; the camera events must be exactly these)
    camera = [(t, e) for t, e in stats.events if e in (CAMERA_LOST, CAMERA_BACK)]
    assert [e for _, e in camera] == [CAMERA_LOST, CAMERA_BACK, CAMERA_LOST, CAMERA_BACK]
    assert stats.corrupt == 2 and stats.reconnects == 1
    assert src.injected["reopen_refused"] >= 2         # it retried while the camera was away
    assert stats.frames_in == 119                      # every frame but the one lost in the unplug
    # the paced stream resumes at its rate after each outage (no catch-up burst): a backlog
    # released after the 0.3 s unplug alone would be ~15 frames at 50 fps, dropped but for the
    # last. On a quiet machine at most the frame held back by the stall and the next one arrive
    # together (2 drops); a machine loaded by other jobs starves the processing thread for a
    # few more (3-4 seen with five busy processes on two cores)
    max_drops = 6
    assert stats.frames_out + stats.dropped == 117 and stats.dropped <= max_drops  # ... minus the two corrupt ones
    assert proc.indices[-1] == 119 and len([i for i in proc.indices if i > 80]) >= 39 - max_drops  # resumed
    t_lost, t_back = camera[0][0], camera[1][0]
    assert 0.25 <= t_back - t_lost <= 0.6
    t_stall, t_resume = camera[2][0], camera[3][0]
    assert 0.2 <= t_resume - t_stall <= 0.6


def test_stop_from_another_thread_within_a_second():
    live = LivePipeline(ListSource(None, fps=30), SleepProcessor(0.01), mapper=TagMapper(),
                        audio=RecordingAudio())
    out = {}

    def runner():
        out["stats"] = live.run()
        out["t_end"] = time.monotonic()

    t = threading.Thread(target=runner)
    t.start()
    time.sleep(0.5)
    t_stop = time.monotonic()
    live.stop_event.set()
    t.join(3)
    assert not t.is_alive()
    assert out["t_end"] - t_stop < 1.0
    assert out["stats"].frames_out > 5
    assert not [th for th in live._threads if th.is_alive()]


def test_lost_audio_keeps_the_pipeline_running(caplog):
    live = LivePipeline(ListSource(make_frames(20, 60), fps=60), SleepProcessor(0.002), mapper=TagMapper(),
                        audio=RecordingAudio(fail_submit=True))
    stats = live.run(seconds=5)
    # (a machine loaded by other jobs may starve the processing thread into dropping a stale frame)
    assert stats.frames_out + stats.dropped == 20 and stats.latency_ms["count"] == stats.frames_out >= 15
    assert "audio output failed" in caplog.text


def test_processing_errors_are_counted_not_fatal():
    class Flaky(SleepProcessor):
        def process(self, frame):
            self.seen.append(frame.index)
            if frame.index % 5 == 0:
                raise CasnavError(f"frame {frame.index}: bad")
            return super().process(frame)

    proc = Flaky(0.001)
    proc.seen = []
    stats = LivePipeline(ListSource(make_frames(20, 60), fps=60), proc).run(seconds=5)
    # every frame is processed on a quiet machine; one loaded by other jobs may starve the
    # processing thread into dropping a few stale frames, which are counted apart
    bad = [i for i in proc.seen if i % 5 == 0]
    assert stats.processing_errors == len(bad) and stats.frames_out == len(proc.seen) - len(bad)
    assert len(proc.seen) + stats.dropped == 20 and proc.seen[-1] == 19  # not fatal: it went on to the end


def test_run_live_wires_recording_detections_and_preview(tmp_path):
    from casnav.io.clip import Clip
    from casnav.io.validate import errors, validate_clip
    from casnav.pipeline.live import run_live

    frames = make_frames(12, fps=30)
    out = tmp_path / "rec"
    stats = run_live(ListSource(frames, fps=30), processor=SleepProcessor(0.002), audio=False, record=out,
                     preview=tmp_path / "preview.avi", seconds=5)
    assert stats.frames_out == 12 and stats.error is None
    assert errors(validate_clip(out)) == [] and len(Clip(out)) == 12
    lines = [json.loads(s) for s in (out / "detections.jsonl").read_text().splitlines()]
    assert [d["frame"] for d in lines] == list(range(12))
    assert (tmp_path / "preview.avi").stat().st_size > 0
    assert stats.latency_ms["count"] == 12  # the real SoundMapper ran on every result


def test_run_live_refuses_raw_frames():
    from casnav.pipeline.live import run_live

    src = ListSource(make_frames(2))
    src.rig = None
    with pytest.raises(CasnavError, match="raw"):
        run_live(src, processor=SleepProcessor(), audio=False)


class _EmptyProcessor(SleepProcessor):
    """No detections: the only sounds are status sounds."""

    def process(self, frame):
        r = super().process(frame)
        return type(r)(r.index, r.t_s, (), None, r.latency_ms, {})


class SonifierAudio:
    """The real synth (casnav.sound.synth.Sonifier) behind the LiveAudio interface, rendered in
    real-time blocks by a thread that stands in for the audio device; keeps what it rendered."""

    def __init__(self, params, clock):
        from casnav.sound.synth import Sonifier

        self.params, self.clock = params, clock
        self.sonifier = Sonifier(params.sample_rate_hz, params)
        self.blocks, self.events = [], []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        import numpy as np

        n = self.params.blocksize_frames
        period = n / self.params.sample_rate_hz
        t_next = self.clock()
        while not self._stop.is_set():
            out = np.zeros((n, 2), np.float32)
            self.sonifier.render(out)
            self.blocks.append((self.clock(), out))
            t_next += period
            time.sleep(max(0.0, t_next - self.clock()))

    def start(self):
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self._thread.join(2)

    def submit(self, scene):
        self.sonifier.set_scene(scene)

    def status(self, event):
        self.events.append((self.clock(), str(event)))
        self.sonifier.status(event)


def test_fault_status_sounds_are_rendered_when_the_events_happen():
    import numpy as np

    from casnav.sound.mapping import SoundMapper
    from casnav.sound.params import SoundParams
    from casnav.sound.status import render_status
    from tests.pipeline.live_fakes import small_rig

    params = SoundParams()
    audio = SonifierAudio(params, time.monotonic).start()
    src = FaultySource(ListSource(make_frames(100, fps=50), fps=50), [Disconnect(10, 0.4), Stall(60, 0.6)])
    live = LivePipeline(src, _EmptyProcessor(0.002), LiveParams(frame_timeout_s=0.3, reconnect_interval_s=0.05),
                        mapper=SoundMapper(small_rig(), params), audio=audio)
    try:
        stats = live.run(seconds=10)
    finally:
        audio.stop()
    names = [e for _, e in audio.events]
    assert [e for e in names if e in (CAMERA_LOST, CAMERA_BACK)] == [CAMERA_LOST, CAMERA_BACK, CAMERA_LOST,
                                                                     CAMERA_BACK]
    t_blocks = np.array([t for t, _ in audio.blocks])
    signal = np.concatenate([b for _, b in audio.blocks])[:, 0].astype(np.float64)
    n = params.blocksize_frames
    loud = np.array([np.abs(b[:, 0]).max() > 1e-3 for _, b in audio.blocks])
    # every status event is followed, within two audio blocks, by its sound; silence elsewhere
    templates = {e: render_status(e, params.sample_rate_hz, params).astype(np.float64) for e in set(names)}
    covered = np.zeros(len(loud), bool)
    for t_e, name in audio.events:
        k = int(np.searchsorted(t_blocks, t_e))
        assert loud[k: k + 3].any(), f"no sound after {name} at block {k}"
        seg = signal[k * n: k * n + len(templates[name]) + 3 * n]
        score = {e: np.max(np.correlate(seg, tpl, "valid")) / np.linalg.norm(tpl) for e, tpl in templates.items()
                 if len(seg) >= len(tpl)}
        assert max(score, key=score.get) == name, (name, score)
        covered[k: k + 3 + len(templates[name]) // n + 1] = True
    assert not loud[~covered].any(), "sound outside of status events (there were no detections)"
    assert stats.frames_out > 50


# ---------------------------------------------------------------------------------------------
# The app for real: `casnav run` in a subprocess with the real stages and the real sound path on a
# private JACK dummy server (paced in real time, like a sound card). The JACK server is started
# here, not in tests/sound, so that this process never re-initialises PortAudio; only the child
# `casnav run` opens the device. In CI (CI=true) a missing JACK is a failure, not a skip.

SIM_W, SIM_H, SIM_FPS, SIM_S = 160, 120, 10.0, 2.5
IN_CI = os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


@pytest.fixture(scope="module")
def jack_env():
    """Environment in which PortAudio's JACK host API reaches a private dummy JACK server."""
    for tool in ("jackd", "jack_wait"):
        if shutil.which(tool) is None:
            msg = f"`{tool}` not found: install jackd2 and libportaudio2 (tools/setup.sh)"
            pytest.fail(msg) if IN_CI else pytest.skip(msg)
    name = f"casnav-live-{os.getpid()}"
    env = dict(os.environ, JACK_DEFAULT_SERVER=name)
    proc = subprocess.Popen(["jackd", "-n", name, "--no-realtime", "-d", "dummy", "-r", "48000", "-p", "480",
                             "-w", "10000", "-m"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            stdin=subprocess.DEVNULL, env=env)
    try:
        ok = subprocess.run(["jack_wait", "-w", "-t", "5"], env=env, capture_output=True)
        if ok.returncode != 0 or proc.poll() is not None:
            msg = "the JACK dummy server did not come up within 5 s"
            pytest.fail(msg) if IN_CI else pytest.skip(msg)
        yield env
    finally:
        stop_process(proc)


@pytest.fixture(scope="module")
def sim_clip(tmp_path_factory):
    from casnav.sim.render import write_scenario

    return write_scenario("car_approach", tmp_path_factory.mktemp("live") / "car", seed=0, width=SIM_W,
                          height=SIM_H, fps=SIM_FPS, seconds=SIM_S)


# objects confirmed from their first hit, so that this short, small clip has detections to compare;
# deep capture and stage queues so that a load spike on a shared machine cannot drop a frame (equality of
# the results needs every frame; bounded latency under overload is tested separately)
TEST_TOML = "[objects]\nmin_hits = 1\n\n[live]\ncapture_queue_size = 64\nstage_queue_size = 64\n"


@pytest.fixture(scope="module")
def test_config(tmp_path_factory):
    from casnav.config import load_config

    path = tmp_path_factory.mktemp("cfg") / "casnav.toml"
    path.write_text(TEST_TOML)
    return path, load_config(path)


@pytest.fixture(scope="module")
def replayed(sim_clip, test_config, tmp_path_factory):
    """The replay of the clip (this also fills the numba cache the child process then loads)."""
    from casnav.pipeline.replay import replay_clip

    out = replay_clip(sim_clip, tmp_path_factory.mktemp("replay"), config=test_config[1], video=False,
                      sound=False, masks=False)
    return [json.loads(s) for s in (out / "detections.jsonl").read_text().splitlines()]


def _casnav(args, env, **kw):
    return subprocess.Popen([sys.executable, "-m", "casnav", *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=str(Path(__file__).resolve().parents[2]), **kw)


def _same_detections(a, b):
    return [(d["frame"], d["objects"], d["nearest"]) for d in a] == \
           [(d["frame"], d["objects"], d["nearest"]) for d in b]


def test_casnav_run_paced_equals_replay_with_real_sound(jack_env, sim_clip, replayed, test_config, tmp_path):
    out = tmp_path / "run"
    p = _casnav(["run", f"clip:{sim_clip}", "--paced", "--record", str(out), "--audio-device", "system",
                 "--config", str(test_config[0]), "--json"], jack_env)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 0, stderr
    summary = json.loads(stdout.strip().splitlines()[-1])
    n = int(SIM_S * SIM_FPS)
    assert summary["frames_in"] == n and summary["dropped"] == 0 and summary["frames_out"] == n, summary
    # the real sound path: the stream was open on the JACK device and ran in real time
    audio = summary["audio"]
    assert audio["available"] and audio["device"] == "system", audio
    assert audio["callbacks"] >= 0.8 * SIM_S * 48000 / 480
    lat = summary["latency_ms"]
    assert lat["count"] == n and 0 < lat["p50"] <= lat["p95"] <= lat["max"]
    assert "latency capture->sound" in stderr and "p95" in stderr
    live = [json.loads(s) for s in (out / "detections.jsonl").read_text().splitlines()]
    assert any(d["objects"] for d in replayed), "the clip should give detections to compare"
    assert _same_detections(live, replayed)
    # latency in the live file is the capture->detection latency, not the processing time
    assert all(d["latency_ms"] >= 0 for d in live)


def test_sigterm_stops_within_a_second_and_leaves_a_valid_recording(jack_env, sim_clip, replayed, tmp_path):
    from casnav.io.clip import Clip
    from casnav.io.validate import errors, validate_clip

    out = tmp_path / "rec"
    p = _casnav(["run", f"clip:{sim_clip}?loop=1", "--paced", "--record", str(out), "--audio-device", "system",
                 "--json"], jack_env)
    ts = out / "timestamps.csv"
    deadline = time.monotonic() + 40
    while time.monotonic() < deadline and p.poll() is None:
        if ts.exists() and len(ts.read_text().splitlines()) > 6:
            break
        time.sleep(0.05)
    assert p.poll() is None, p.communicate()[1]
    t0 = time.monotonic()
    p.send_signal(signal.SIGTERM)
    stdout, stderr = p.communicate(timeout=10)
    elapsed = time.monotonic() - t0
    assert elapsed < 1.0, f"shutdown took {elapsed:.2f} s: {stderr}"
    assert p.returncode == 0, stderr
    assert errors(validate_clip(out)) == []
    clip = Clip(out)
    assert len(clip) >= 6
    summary = json.loads(stdout.strip().splitlines()[-1])
    assert summary["recorder"]["frames_written"] == len(clip)
    assert summary["latency_ms"]["p95"] is not None


def test_real_stages_fed_four_times_too_fast_drop_frames_and_keep_latency_bounded(sim_clip, replayed):
    import numpy as np

    from casnav.config import Config
    from casnav.pipeline.process import FrameProcessor
    from casnav.sources.spec import open_source

    cfg = Config()
    with open_source(f"clip:{sim_clip}") as src:   # how fast can the stages go here, now?
        proc = FrameProcessor(src.rig, cfg)
        cost = []
        for i, frame in enumerate(src):
            t = time.perf_counter()
            proc.process(frame)
            cost.append(time.perf_counter() - t)
            if i == 7:
                break
        proc.close()
    cost_s = float(np.median(cost[2:]))
    results = []
    # pipelined, the depth and the motion stage run on two threads: at most twice the frames of
    # the sequential cost go through (fed at twice it, a well balanced pair drops few: 19 % once)
    with open_source(f"clip:{sim_clip}?loop=1", fps=4.0 / cost_s) as src:
        proc = FrameProcessor(src.rig, cfg)
        pipe = LivePipeline(src, proc, cfg.live, on_result=results.append)
        stats = pipe.run(seconds=max(2.0, 40 * cost_s))
        proc.close()
    in_flight = stats.frames_in - stats.frames_out - stats.dropped
    assert pipe.pipelined
    assert 0 <= in_flight <= 4  # at most one per queue (capture, stage) and per stage thread
    assert stats.dropped >= 0.3 * stats.frames_in, stats.to_json()   # half or more cannot be processed
    assert stats.latency_ms["count"] == stats.frames_out == len(results)
    # bounded: a frame waits at most for the frame being processed, then takes its own time
    # (per frame, from the stages' own timings, so the bound holds however loaded the machine is)
    proc_ms = [sum(r.stage_ms.values()) for r in results]
    slack_ms = 100.0  # capture, queue hand-over and thread scheduling on a loaded 2-core machine
    for i in range(1, len(results)):
        assert results[i].latency_ms <= proc_ms[i - 1] + proc_ms[i] + slack_ms, (i, results[i].latency_ms)
    assert OVERLOAD in [e for _, e in stats.events]


def test_a_hand_over_the_camera_is_announced_and_so_is_its_lifting(sim_clip, test_config):
    """The real stages on a paced clip whose lenses are covered for 1 s (frames 5-14 at 10 fps):
    the frames keep coming, so the camera is not lost, but the processor says the view is
    blocked, the live loop sounds it (and nothing else), and says when it is clear again."""
    from casnav.pipeline.process import FrameProcessor
    from casnav.sources.faults import Cover
    from casnav.sources.spec import open_source

    cfg = test_config[1]
    results = []
    with open_source(f"clip:{sim_clip}") as inner:
        src = FaultySource(inner, [Cover(5, 10)])
        proc = FrameProcessor(src.rig, cfg)
        audio = RecordingAudio()
        live = LivePipeline(src, proc, cfg.live, mapper=TagMapper(), audio=audio, on_result=results.append)
        stats = live.run(seconds=30)
        proc.close()
    names = [e for _, e in stats.events if e not in (OVERLOAD, "recovered")]  # (a loaded host may add these)
    assert names == ["view_blocked", "view_clear"], stats.events
    assert audio.events == [e for _, e in stats.events]
    assert stats.frames_out == 25 and stats.dropped == 0 and src.injected["covered"] == 10
    said = {r.status: r.index for r in results if r.status is not None}
    assert said["view_blocked"] == 5 + 5 and 15 < said["view_clear"] <= 15 + 3, said


def test_live_results_equal_the_stages_run_frame_by_frame(sim_clip, replayed, test_config):
    """Same stages, same results: depth, motion evidence and objects of every frame of a paced live
    run equal those of the FrameProcessor run directly on the clip (the detections alone may be
    empty on so short a clip, so the dense and sparse intermediate results are compared too)."""
    import numpy as np

    from casnav.pipeline.process import FrameProcessor
    from casnav.sources.spec import open_source

    def digest(r):
        m = r.motion
        return (r.index, tuple(o.to_json()["box"] for o in r.objects), r.nearest,
                np.nan_to_num(r.depth.disparity_px, nan=-1.0).tobytes(),
                m.track_ids.tobytes(), np.round(m.points_px, 3).tobytes(), m.moving.tobytes())

    cfg = test_config[1]
    with open_source(f"clip:{sim_clip}") as src:
        proc = FrameProcessor(src.rig, cfg)
        direct = [digest(proc.process(f)) for f in src]
        proc.close()
    got = []
    deep = dataclasses.replace(cfg, live=dataclasses.replace(cfg.live, capture_queue_size=64,
                                                              stage_queue_size=64))
    with open_source(f"clip:{sim_clip}", paced=True) as src:
        proc = FrameProcessor(src.rig, deep)
        pipe = LivePipeline(src, proc, deep.live, on_result=lambda r: got.append(digest(r)))
        stats = pipe.run(seconds=60)
        proc.close()
    assert stats.dropped == 0 and len(got) == len(direct) == int(SIM_S * SIM_FPS)
    assert sum(len(np.frombuffer(d[4], np.int64)) for d in direct) > 0  # tracks were there to compare
    for a, b in zip(got, direct):
        assert a == b, f"frame {a[0]} differs"


def test_a_30fps_clip_live_and_in_replay_is_thinned_to_the_same_frames(test_config, tmp_path):
    """The thinning to the analysis rate is part of both paths: a 30 fps clip run live (paced, deep
    queues: no drops) analyses the frames a replay of it analyses, with the same detections."""
    from casnav.pipeline.process import FrameProcessor
    from casnav.pipeline.replay import replay_clip
    from casnav.sim.render import write_scenario
    from casnav.sources.spec import open_source

    clip = write_scenario("crossing", tmp_path / "c30", seed=1, width=SIM_W, height=SIM_H, fps=30.0, seconds=1.0)
    cfg = test_config[1]
    out = replay_clip(clip, tmp_path / "replay", config=cfg, video=False, sound=False, masks=False)
    replayed = [json.loads(s) for s in (out / "detections.jsonl").read_text().splitlines()]
    assert [d["frame"] for d in replayed] == list(range(0, 30, 2))
    got = []
    with open_source(f"clip:{clip}", paced=True) as src:
        proc = FrameProcessor(src.rig, cfg)
        pipe = LivePipeline(src, proc, cfg.live, on_result=lambda r: got.append(r.to_json()))
        stats = pipe.run(seconds=30)
        proc.close()
    assert (stats.frames_in, stats.skipped, stats.dropped) == (30, 15, 0), stats.to_json()
    assert _same_detections(got, replayed)


class _NearProcessor(SleepProcessor):
    """One approaching object 2 m ahead on every frame: the sound map has a cue to send."""

    def process(self, frame):
        from casnav.types import FrameResult, TrackedObject

        time.sleep(self.cost_s)
        o = TrackedObject(5, (20, 10, 40, 40), 2.0, (0.0, 0.0, 2.0), (0.0, 0.0, -1.0), True, 2.0, 0.95)
        return FrameResult(frame.index, frame.t_s, (o,), 5, 1.0, {})


def test_haptics_receive_cues_and_status_and_a_lost_port_does_not_stop_the_app():
    import os

    from casnav.haptics.protocol import MotorFrame, StatusMessage, decode
    from casnav.pipeline.live import run_live

    master, slave = os.openpty()
    port = os.ttyname(slave)
    received = bytearray()
    stop_reading = threading.Event()

    def reader():
        while not stop_reading.is_set():
            try:
                chunk = os.read(master, 4096)
            except OSError:
                return
            received.extend(chunk)
            if len(received) > 200:  # cues arrived: unplug the belt
                stop_reading.set()
                os.close(master)
                return

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    src = FaultySource(ListSource(make_frames(60, fps=30), fps=30), [Disconnect(3, 0.2)])
    stats = run_live(src, processor=_NearProcessor(0.002), audio=False, haptics_port=port, seconds=10)
    os.close(slave)
    t.join(2)
    msgs = [decode(line) for line in bytes(received).splitlines() if line.strip().startswith(b"$")]
    assert any(isinstance(m, MotorFrame) and max(m.intensities, default=0) > 0 for m in msgs)
    assert any(isinstance(m, StatusMessage) for m in msgs)
    # kept running after the port vanished (a few frames in): every frame processed, or (on a loaded
    # host, as in the other live tests) dropped by the newest-frame queue
    assert stats.frames_out + stats.dropped == 59 and stats.frames_out >= 50 and stats.error is None, \
        stats.to_json()


def test_casnav_bench_live_prints_the_json_summary_last(sim_clip, replayed, capsys):
    from casnav.cli import main

    # a clip recorded at 10 fps replayed at 20 fps, longer than the clip: it loops
    assert main(["bench", "live", f"clip:{sim_clip}", "--fps", "20", "--seconds", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert {"frames_in", "frames_out", "dropped", "fps_out", "latency_ms"} <= set(out)
    assert set(out["latency_ms"]) == {"p50", "p95", "max"}
    assert out["frames_in"] == pytest.approx(20 * 3, abs=4)            # paced at --fps, not the clip's
    assert out["frames_in"] > int(SIM_S * SIM_FPS)                      # looped
    assert out["frames_in"] - 2 <= out["frames_out"] + out["dropped"] <= out["frames_in"]
    assert out["latency_ms"]["p95"] is not None and out["size"] == [SIM_W, SIM_H]


def test_a_slow_starting_camera_is_not_reported_lost():
    class SlowStart(ListSource):
        def _gen(self):
            time.sleep(0.5)  # e.g. an OAK booting, or a simulation rendering
            yield from super()._gen()

    stats = LivePipeline(SlowStart(make_frames(10, 30), fps=30), SleepProcessor(0.001),
                         LiveParams(frame_timeout_s=0.2)).run(seconds=5)
    assert stats.frames_out == 10 and stats.events == []


def test_progress_is_reported_while_running():
    seen = []
    stats = LivePipeline(ListSource(make_frames(40, 40), fps=40), SleepProcessor(0.001)).run(
        seconds=5, progress=lambda s: seen.append((s.seconds, s.frames_out)), progress_interval_s=0.2)
    # (a machine loaded by other jobs may starve the processing thread into dropping a stale frame)
    assert len(seen) >= 3 and stats.frames_out + stats.dropped == 40 and stats.frames_out >= 30
    assert [n for _, n in seen] == sorted(n for _, n in seen) and seen[-1][1] <= stats.frames_out


def test_device_depth_runs_on_the_cameras_disparity_and_needs_it():
    """With [depth] method = "device" the real stages run on the disparity the frames carry (as
    from oak:?disparity=1: no CPU stereo); a source without it is refused up front, saying what
    to do."""
    import numpy as np

    from casnav.config import Config
    from casnav.pipeline.live import run_live

    cfg = dataclasses.replace(Config(), depth=dataclasses.replace(Config().depth, method="device"))
    frames = [dataclasses.replace(f, disparity_px=np.full(f.left.shape, 2.5, np.float32))
              for f in make_frames(12, 30)]
    src = ListSource(frames, fps=30)
    with pytest.raises(CasnavError, match="oak:\\?disparity=1"):
        run_live(src, cfg, audio=False, seconds=5)
    src.with_disparity = True
    stats = run_live(src, cfg, audio=False, seconds=10)
    assert stats.skipped == 6  # 30 fps thinned to the analysis rate
    assert stats.frames_out + stats.dropped == 6 and stats.processing_errors == 0, stats.to_json()
    from casnav.pipeline.process import FrameProcessor

    proc = FrameProcessor(src.rig, cfg)
    try:
        depth = proc.process(frames[0]).depth
    finally:
        proc.close()
    assert (depth.disparity_px == 2.5).all()
    np.testing.assert_allclose(depth.depth_m, src.rig.f_px * src.rig.baseline_m / 2.5, rtol=1e-6)


def test_an_unsynchronised_camera_is_metered_and_said():
    """Pairs whose right image came 5-9 ms late: the run's summary meters the offsets and says
    what they mean; a synchronised camera's summary has none."""
    from casnav.commands.run import format_summary

    frames = [dataclasses.replace(f, right_offset_s=(5 + i % 5) / 1e3) for i, f in enumerate(make_frames(20, 20))]
    stats = LivePipeline(ListSource(frames, fps=20), SleepProcessor(0.001)).run(seconds=5)
    off = stats.right_offset_ms
    assert off["count"] == stats.frames_out == 20 and off["p50"] == pytest.approx(7.0) and off["max"] == 9.0
    assert stats.to_json()["right_offset_ms"] == off
    assert "unsynchronised cameras: right image p50 7.0 ms, max 9.0 ms" in format_summary(stats)
    synced = LivePipeline(ListSource(make_frames(10, 20), fps=20), SleepProcessor(0.001)).run(seconds=5)
    assert synced.right_offset_ms is None and "unsynchronised" not in format_summary(synced)


_WARM_UP_CHECK = r"""
import sys
from numba.core.registry import CPUDispatcher
from casnav.config import Config
from casnav.pipeline.live import warm_up
from casnav.pipeline.process import FrameProcessor
from casnav.sim import render as sim_render

def used():
    return {f"{n}.{k}": len(v.signatures) for n, m in list(sys.modules.items()) if n.startswith("casnav")
            for k, v in vars(m).items() if isinstance(v, CPUDispatcher)}

clip = sim_render.render_scenario("two_objects", seed=1, seconds=2.0)
frames = [clip.render(i).frame for i in range(clip.n_frames)]  # (the renderer's own kernels first)
warm_up(clip.rig, Config())
before = used()
proc = FrameProcessor(clip.rig, Config())
for frame in frames:
    proc.process(frame)
proc.close()
late = sorted(k for k, v in used().items() if v > before.get(k, 0))
print("late:", ",".join(late))
"""


def test_the_warm_up_runs_every_kernel_a_real_scene_needs():
    """After ``warm_up`` no numba kernel is first needed by real frames: where the cache is cold
    (a fresh install, an update), such a kernel would compile in the middle of the live run and
    hold the wearer's first minutes in overload. A fresh process, so no other test's kernels count."""
    pytest.importorskip("casnav.sim")
    out = subprocess.run([sys.executable, "-c", _WARM_UP_CHECK], capture_output=True, text=True, timeout=600,
                         cwd=Path(__file__).resolve().parents[2])
    assert out.returncode == 0, out.stderr[-2000:]
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("late:")]
    assert line == ["late: "], out.stdout[-2000:]


@pytest.mark.parametrize("w, h", [(640, 400), (320, 240), (64, 48), (20, 12)])
def test_warm_up_frames_fit_any_image_size_and_show_a_mover_where_it_fits(w, h):
    import numpy as np

    from casnav.pipeline.live import WARMUP_FRAMES, WARMUP_MOVER_DISPARITY_PX, warm_up_frames
    from tests.pipeline.live_fakes import small_rig

    frames = warm_up_frames(small_rig(w, h), 1.6)
    assert len(frames) == WARMUP_FRAMES
    for f in frames:
        assert f.left.shape == f.right.shape == f.disparity_px.shape == (h, w) and f.left.dtype == "uint8"
    mid = [f.disparity_px[h // 2] == WARMUP_MOVER_DISPARITY_PX for f in frames]  # its row: the wall elsewhere
    assert mid[0].any() == (w != 20)  # a 20x12 image has no room for it
    if mid[0].any():  # it moves by itself: 2 px per frame to the right
        assert np.diff([np.nonzero(m)[0][0] for m in mid[:3]]).tolist() == [2, 2]
