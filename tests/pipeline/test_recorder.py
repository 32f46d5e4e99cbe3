import threading
import time

import numpy as np
import pytest

from casnav.errors import CasnavError
from casnav.io.clip import Clip
from casnav.io.validate import errors, validate_clip
from casnav.pipeline.live import LivePipeline
from casnav.pipeline.recorder import Recorder, record_source
from casnav.sources.faults import Disconnect, FaultySource
from tests.pipeline.live_fakes import ListSource, SleepProcessor, make_frames, small_rig


def _errors(path):
    return errors(validate_clip(path))


def test_records_every_frame_into_a_valid_clip(tmp_path):
    frames = make_frames(12)
    rec = Recorder(tmp_path / "c", 30.0, small_rig(), source="test", fsync=False).start()
    for f in frames:
        assert rec.submit(f)
    rec.stop()
    assert rec.frames_written == 12 and rec.dropped == 0 and rec.stopped_reason is None
    assert _errors(tmp_path / "c") == []
    clip = Clip(tmp_path / "c")
    assert len(clip) == 12
    for a, b in zip(clip, frames):
        assert np.array_equal(a.left, b.left) and a.t_s == pytest.approx(b.t_s)


def test_disk_filling_stops_recording_cleanly(tmp_path, caplog):
    free = [10_000_000_000]

    def free_bytes(_path):
        free[0] -= 3_000_000_000  # each check sees 3 GB less
        return free[0]

    rec = Recorder(tmp_path / "c", 30.0, small_rig(), min_free_mb=1500, free_bytes=free_bytes, fsync=False)
    rec.start()  # check 1: 7 GB free
    for f in make_frames(6):
        rec.submit(f)
        time.sleep(0.01)
    rec.stop()
    # checks before frames 0 and 1 see 4 GB and 1 GB: one frame written, then a clean stop
    assert rec.frames_written == 1
    assert "MB free" in rec.stopped_reason and "Free some space" in rec.stopped_reason
    assert not rec.submit(make_frames(1)[0])
    assert _errors(tmp_path / "c") == [] and len(Clip(tmp_path / "c")) == 1
    assert "recording stopped" in caplog.text


def test_no_room_at_start_is_an_error(tmp_path):
    with pytest.raises(CasnavError, match="MB free"):
        Recorder(tmp_path / "c", 30.0, small_rig(), min_free_mb=100, free_bytes=lambda p: 0).start()


def test_existing_clip_is_not_overwritten(tmp_path):
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "x.txt").write_text("mine")
    with pytest.raises(CasnavError, match="not empty"):
        Recorder(tmp_path / "c", 30.0, small_rig()).start()


def test_raw_source_cannot_be_recorded(tmp_path):
    with pytest.raises(CasnavError, match="calibration"):
        Recorder(tmp_path / "c", 30.0, None)


def test_a_slow_disk_drops_frames_and_counts_them(tmp_path, monkeypatch):
    from casnav.io import clip as clip_mod

    rec = Recorder(tmp_path / "c", 30.0, small_rig(), queue_size=2, fsync=False).start()
    real_write = clip_mod.ClipWriter.write
    monkeypatch.setattr(clip_mod.ClipWriter, "write", lambda self, f: (time.sleep(0.05), real_write(self, f)))
    for f in make_frames(20):
        rec.submit(f)
    rec.stop(timeout_s=2)
    assert rec.dropped > 0 and rec.frames_written + rec.dropped == 20
    assert _errors(tmp_path / "c") == []


def test_live_pipeline_records_while_processing(tmp_path):
    frames = make_frames(15, fps=60)
    rec = Recorder(tmp_path / "c", 60.0, small_rig(), fsync=False)
    stats = LivePipeline(ListSource(frames, fps=60), SleepProcessor(0.002), recorder=rec).run(seconds=5)
    # every captured frame is recorded, whether or not processing kept up: on a loaded 2-core
    # machine the processing thread may drop a frame at 60 fps, the recording must not
    assert stats.recorder["frames_written"] == 15 and stats.recorder["dropped"] == 0
    assert stats.frames_out + stats.dropped == 15 and stats.frames_out >= 13
    assert _errors(tmp_path / "c") == [] and len(Clip(tmp_path / "c")) == 15


def test_record_source_survives_a_disconnect(tmp_path):
    src = FaultySource(ListSource(make_frames(20, fps=100), fps=100), [Disconnect(5, 0.2)])
    summary = record_source(src, tmp_path / "c", reconnect_interval_s=0.05, min_free_mb=0)
    assert summary["frames_written"] == 19 and summary["stopped_reason"] is None
    assert _errors(tmp_path / "c") == []


def test_record_source_stops_on_the_event(tmp_path):
    stop = threading.Event()
    threading.Timer(0.3, stop.set).start()
    t0 = time.monotonic()
    summary = record_source(ListSource(None, fps=30), tmp_path / "c", stop_event=stop, min_free_mb=0)
    assert time.monotonic() - t0 < 1.3
    assert summary["frames_written"] >= 5
    assert _errors(tmp_path / "c") == []


def test_casnav_record_cli(tmp_path, capsys, monkeypatch):
    import sys

    from casnav.cli import main
    from casnav.io.clip import ClipWriter

    src = tmp_path / "src"
    with ClipWriter(src, 30.0, small_rig(), fsync=False) as w:
        for f in make_frames(10):
            w.write(f)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False)  # stderr into a log: plain lines, none redrawn
    assert main(["record", f"clip:{src}", str(tmp_path / "out"), "--min-free-mb", "0"]) == 0
    printed = capsys.readouterr()
    assert "recorded 10 frames" in printed.out
    assert "\r" not in printed.err and printed.err.splitlines()[0].startswith("recording: 10 frames, ")
    assert _errors(tmp_path / "out") == [] and len(Clip(tmp_path / "out")) == 10
    # an existing clip is refused with a clear message
    assert main(["record", f"clip:{src}", str(tmp_path / "out"), "--min-free-mb", "0"]) == 1
    assert "not empty" in capsys.readouterr().err


def test_a_killed_recording_leaves_a_valid_clip(tmp_path):
    """SIGKILL (no cleanup at all) in the middle of `casnav record`: the committed frames form a
    valid clip."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    from casnav.io.clip import ClipWriter

    src = tmp_path / "src"
    with ClipWriter(src, 30.0, small_rig(), fsync=False) as w:
        for f in make_frames(10):
            w.write(f)
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "casnav", "record", f"clip:{src}?loop=1", str(out), "--paced",
                          "--min-free-mb", "0"], cwd=str(Path(__file__).resolve().parents[2]),
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    ts = out / "timestamps.csv"
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and p.poll() is None:
        if ts.exists() and len(ts.read_text().splitlines()) > 15:
            break
        time.sleep(0.02)
    assert p.poll() is None, p.stderr.read()
    os.kill(p.pid, signal.SIGKILL)
    p.wait(5)
    p.stderr.close()
    assert _errors(out) == []
    # >= 15 timestamp rows were on disk; the frame being committed when killed may not count
    assert len(Clip(out)) >= 14
