import json

import cv2
import numpy as np
import pytest

from casnav.errors import CalibrationError, CasnavError, ClipFormatError
from casnav.io import clip as clipmod
from casnav.io.clip import Clip, ClipWriter, DiskFullError, open_clip
from casnav.rig import Rig
from casnav.types import StereoFrame

from tests.io.clipgen import FPS, HEIGHT, WIDTH, make_frame, small_rig


def write_clip(path, n, seed=1, color=False, gt=False, **kw):
    frames = [make_frame(i, seed, color=color, gt=gt) for i in range(n)]
    with ClipWriter(path, FPS, small_rig(), source="test", **kw) as w:
        for f in frames:
            w.write(f)
    return frames


def assert_same_frame(a: StereoFrame, b: StereoFrame):
    assert a.left.dtype == b.left.dtype and a.left.shape == b.left.shape
    np.testing.assert_array_equal(a.left, b.left)
    np.testing.assert_array_equal(a.right, b.right)
    assert a.t_s == b.t_s  # bit-exact


@pytest.mark.parametrize("color", [False, True])
def test_round_trip_bit_exact_with_gt(tmp_path, color):
    frames = write_clip(tmp_path / "c", 4, color=color, gt=True)
    c = Clip(tmp_path / "c")
    assert len(c) == 4 and c.fps == FPS and c.size == (WIDTH, HEIGHT) and c.has_gt
    assert c.source == "test" and c.meta["recording"] is False
    assert c.rig.f_px == 50.0 and c.rig.baseline_m == pytest.approx(0.075)
    np.testing.assert_array_equal(c.timestamps, [f.t_s for f in frames])
    got = list(c)
    assert [g.index for g in got] == [0, 1, 2, 3]
    for g, f in zip(got, frames):
        assert_same_frame(g, f)
        assert g.left.shape == ((HEIGHT, WIDTH, 3) if color else (HEIGHT, WIDTH))
        # disparity values are multiples of 1/256 px: exact, NaN where unknown
        assert g.gt.disparity_px.dtype == np.float32
        np.testing.assert_array_equal(np.isnan(g.gt.disparity_px), np.isnan(f.gt.disparity_px))
        np.testing.assert_array_equal(g.gt.disparity_px, f.gt.disparity_px)
        assert g.gt.moving_ids.dtype == np.uint16
        np.testing.assert_array_equal(g.gt.moving_ids, f.gt.moving_ids)
        assert g.gt.objects == f.gt.objects  # floats, extras ("class") and all
    assert c.gt_objects(2) == frames[2].gt.objects
    assert_same_frame(c.frame(-1), frames[3])
    with pytest.raises(IndexError):
        c.frame(4)


def test_files_follow_spec(tmp_path):
    write_clip(tmp_path / "c", 2, gt=True)
    p = tmp_path / "c"
    meta = json.loads((p / "meta.json").read_text())
    assert {k: meta[k] for k in ("format", "version", "fps", "frames", "width", "height", "rectified")} == \
        {"format": "casnav-clip", "version": 1, "fps": FPS, "frames": 2, "width": WIDTH, "height": HEIGHT,
         "rectified": True}
    assert (p / "timestamps.csv").read_text().splitlines()[0] == "frame,t_s"
    d = cv2.imread(str(p / "gt/disparity/000001.png"), cv2.IMREAD_UNCHANGED)
    assert d.dtype == np.uint16
    ref = make_frame(1, 1, gt=True).gt.disparity_px
    np.testing.assert_array_equal(d[np.isnan(ref)], 0)
    np.testing.assert_array_equal(d[~np.isnan(ref)] / 256.0, ref[~np.isnan(ref)])
    lines = (p / "gt/objects.jsonl").read_text().splitlines()
    assert [json.loads(s)["frame"] for s in lines] == [0, 1]
    assert json.loads(lines[0])["objects"][0]["class"] == "car"
    fs = cv2.FileStorage(str(p / "calib.yaml"), cv2.FILE_STORAGE_READ)
    assert fs.getNode("P1").mat()[0, 0] == 50.0
    assert not list(p.rglob(".tmp-*"))


def test_no_gt_clip_and_open_clip(tmp_path):
    frames = write_clip(tmp_path / "c", 3)
    c = open_clip(tmp_path / "c")
    assert isinstance(c, Clip) and not c.has_gt
    assert not (tmp_path / "c" / "gt").exists()
    for g, f in zip(c, frames):
        assert g.gt is None
        assert_same_frame(g, f)
    assert c.gt_objects(0) is None
    assert c.duration_s == pytest.approx(frames[2].t_s - frames[0].t_s + 1 / FPS)


def test_reads_png_written_by_another_program(tmp_path):
    """A clip written with cv2.imwrite (BGR, with an alpha channel on one side), extra files and keys."""
    p = tmp_path / "other"
    (p / "left").mkdir(parents=True)
    (p / "right").mkdir()
    small_rig().save(p / "calib.yaml")
    (p / "meta.json").write_text(json.dumps({"format": "casnav-clip", "version": 1, "fps": 10, "frames": 1,
                                             "width": WIDTH, "height": HEIGHT, "rectified": True,
                                             "source": "x", "camera": {"model": "foo"}}))
    (p / "timestamps.csv").write_text("frame,t_s\n0,0.5\n")
    (p / "notes.txt").write_text("ignored")
    img = np.random.default_rng(0).integers(0, 256, (HEIGHT, WIDTH, 3), dtype=np.uint8)
    cv2.imwrite(str(p / "left/000000.png"), img)
    cv2.imwrite(str(p / "right/000000.png"), cv2.cvtColor(img, cv2.COLOR_BGR2BGRA))
    f = Clip(p).frame(0)
    np.testing.assert_array_equal(f.left, img)
    np.testing.assert_array_equal(f.right, img)
    assert f.t_s == 0.5


def test_unrectified_clip_is_rectified_on_read(tmp_path):
    w, h = 96, 72
    K = np.array([[80.0, 0, 47.0], [0, 80.0, 36.0], [0, 0, 1]])
    D = np.array([[-0.1, 0.01, 0.0, 0.0, 0.0]])
    ang = np.deg2rad(2.0)
    R = cv2.Rodrigues(np.array([0.0, ang, 0.0]))[0]
    raw = Rig((w, h), K, D, K.copy(), D.copy(), R, np.array([-0.075, 0.0, 0.002]))
    rng = np.random.default_rng(5)
    left = cv2.GaussianBlur(rng.integers(0, 256, (h, w), dtype=np.uint8), (5, 5), 1.5)
    right = cv2.GaussianBlur(rng.integers(0, 256, (h, w), dtype=np.uint8), (5, 5), 1.5)
    with ClipWriter(tmp_path / "u", 10.0, raw, rectified=False) as wr:
        wr.write(StereoFrame(0, 0.0, left, right))
    c = Clip(tmp_path / "u")
    assert c.rectified_on_read
    R1, R2, P1, P2, _, _, _ = cv2.stereoRectify(K, D, K, D, (w, h), R, raw.T.reshape(3, 1),
                                                flags=cv2.CALIB_ZERO_DISPARITY, alpha=0.0)
    m1 = cv2.initUndistortRectifyMap(K, D, R1, P1, (w, h), cv2.CV_32FC1)
    m2 = cv2.initUndistortRectifyMap(K, D, R2, P2, (w, h), cv2.CV_32FC1)
    exp_l = cv2.remap(left, m1[0], m1[1], cv2.INTER_LINEAR)
    exp_r = cv2.remap(right, m2[0], m2[1], cv2.INTER_LINEAR)
    f = c.frame(0)
    np.testing.assert_array_equal(f.left, exp_l)
    np.testing.assert_array_equal(f.right, exp_r)
    assert not np.array_equal(f.left, left)  # it really was remapped
    assert c.rig.f_px == pytest.approx(P1[0, 0]) and c.rig.cx == pytest.approx(P1[0, 2])
    assert c.rig.cy == pytest.approx(P1[1, 2])
    assert c.rig.baseline_m == pytest.approx(np.linalg.norm(raw.T), rel=1e-6)
    assert c.rig.image_size == (w, h)


def test_writer_refuses_nonempty_folder_and_overwrites_only_its_entries(tmp_path):
    p = tmp_path / "c"
    write_clip(p, 2)
    (p / "keep.txt").write_text("mine")
    with pytest.raises(CasnavError, match=r"c: folder exists and is not empty"):
        ClipWriter(p, FPS, small_rig())
    write_clip(p, 1, seed=9, overwrite=True)
    assert (p / "keep.txt").read_text() == "mine"
    assert len(Clip(p)) == 1 and not (p / "left/000001.png").exists()


def test_writer_rejects_size_change_and_bad_timestamps(tmp_path):
    with ClipWriter(tmp_path / "c", FPS, small_rig()) as w:
        w.write(make_frame(0, 1))
        big = make_frame(1, 1, width=WIDTH + 2)
        with pytest.raises(ClipFormatError, match=r"frame 1: left image is 66x48 but the clip is 64x48"):
            w.write(big)
        f0 = make_frame(0, 1)
        with pytest.raises(ClipFormatError, match=r"frame 1: timestamp .* not after"):
            w.write(f0)
        with pytest.raises(ClipFormatError, match="ground truth parts"):
            w.write(make_frame(1, 1, gt=True))
        w.write(make_frame(1, 1))
    assert len(Clip(tmp_path / "c")) == 2
    with pytest.raises(CalibrationError):
        ClipWriter(tmp_path / "d", FPS, Rig((4, 4), np.eye(3), np.zeros((1, 5)), np.eye(3), np.zeros((1, 5)),
                                           np.eye(3), np.array([-0.1, 0, 0])))


def test_exception_mid_frame_rolls_back(tmp_path, monkeypatch):
    """An exception after some of a frame's files were written leaves no trace of that frame."""
    p = tmp_path / "c"
    frames = [make_frame(i, 2, gt=True) for i in range(3)]
    w = ClipWriter(p, FPS, small_rig())
    w.write(frames[0])
    w.write(frames[1])
    real = clipmod.write_atomic
    calls = []

    def failing(path, data, fsync):
        calls.append(path)
        if len(calls) == 3:  # left, right written; fail on the gt disparity
            raise OSError(5, "I/O error")
        real(path, data, fsync)

    monkeypatch.setattr(clipmod, "write_atomic", failing)
    with pytest.raises(OSError):
        w.write(frames[2])
    monkeypatch.setattr(clipmod, "write_atomic", real)
    w.close()
    assert not (p / "left/000002.png").exists() and not (p / "right/000002.png").exists()
    c = Clip(p)
    assert len(c) == 2 and c.meta["recording"] is False
    assert len((p / "timestamps.csv").read_text().splitlines()) == 3
    assert len((p / "gt/objects.jsonl").read_text().splitlines()) == 2
    assert_same_frame(c.frame(1), frames[1])


def test_disk_full_closes_cleanly(tmp_path, monkeypatch):
    p = tmp_path / "c"
    w = ClipWriter(p, FPS, small_rig(), min_free_bytes=10_000_000)
    free = {"v": 10**12}

    class Usage:
        @property
        def free(self):
            return free["v"]

    monkeypatch.setattr(clipmod.shutil, "disk_usage", lambda _p: Usage())
    w.write(make_frame(0, 3))
    w.write(make_frame(1, 3))
    free["v"] = 5_000_000
    with pytest.raises(DiskFullError, match=r"only 5.0 MB free .* stopped after 2 frames"):
        w.write(make_frame(2, 3))
    assert w.closed
    c = Clip(p)
    assert len(c) == 2 and c.meta["recording"] is False


@pytest.mark.parametrize("meta_fails_too", [False, True])
def test_enospc_during_write_is_disk_full(tmp_path, monkeypatch, meta_fails_too):
    p = tmp_path / "c"
    w = ClipWriter(p, FPS, small_rig())
    w.write(make_frame(0, 3))
    real = clipmod.write_atomic

    def full(path, data, fsync):
        if path.suffix == ".png" or meta_fails_too:
            raise OSError(28, "No space left on device")
        real(path, data, fsync)

    monkeypatch.setattr(clipmod, "write_atomic", full)
    with pytest.raises(DiskFullError, match="disk full while writing frame 1"):
        w.write(make_frame(1, 3))
    assert w.closed
    c = Clip(p)
    assert len(c) == 1 and c.meta["recording"] is meta_fails_too
    assert_same_frame(c.frame(0), make_frame(0, 3))


def test_reader_errors_name_the_file(tmp_path):
    with pytest.raises(ClipFormatError, match=r"nope: not a folder"):
        Clip(tmp_path / "nope")
    write_clip(tmp_path / "c", 2)
    (tmp_path / "c" / "left" / "000001.png").write_bytes(b"\x89PNG\r\n\x1a\ngarbage")
    c = Clip(tmp_path / "c")
    c.frame(0)
    with pytest.raises(ClipFormatError, match=r"left/000001.png \(frame 1\): not a readable PNG"):
        c.frame(1)


def test_signal_during_a_write_is_handled_after_the_commit(tmp_path, monkeypatch):
    """SIGTERM arriving while a frame is being written: the frame completes, then the clip closes."""
    import os
    import signal

    from casnav.io.validate import validate_clip

    p = tmp_path / "c"
    before = signal.getsignal(signal.SIGTERM)
    w = ClipWriter(p, FPS, small_rig(), install_signal_handlers=True)
    w.write(make_frame(0, 6, gt=True))
    real = clipmod.write_atomic

    def write_then_signal(path, data, fsync):
        real(path, data, fsync)
        if path.name == "000001.png" and path.parent.name == "left":
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(clipmod, "write_atomic", write_then_signal)
    with pytest.raises(SystemExit) as exc:
        w.write(make_frame(1, 6, gt=True))
    assert exc.value.code == 128 + signal.SIGTERM
    assert w.closed and w.frames_written == 2
    assert signal.getsignal(signal.SIGTERM) is before  # handlers restored
    assert validate_clip(p) == []
    c = Clip(p)
    assert len(c) == 2 and c.meta["recording"] is False
    assert_same_frame(c.frame(1), make_frame(1, 6, gt=True))


def test_an_unsynchronised_pair_keeps_its_right_capture_times(tmp_path):
    """Two free-running cameras: each frame's right_offset_s survives the clip, in a file of ours
    (right_timestamps.csv, "frame,t_s" of the right images), started at the first late frame
    with the earlier frames' left times; a synchronised clip has no such file."""
    from dataclasses import replace

    write_clip(tmp_path / "sync", 2)
    assert not (tmp_path / "sync" / "right_timestamps.csv").exists()
    assert all(f.right_offset_s == 0.0 for f in open_clip(tmp_path / "sync"))

    offsets = [0.0, 0.0, 0.004, -0.0075, 0.011]
    frames = [replace(make_frame(i, 3), right_offset_s=o) for i, o in enumerate(offsets)]
    p = tmp_path / "late"
    with ClipWriter(p, FPS, small_rig()) as w:
        for f in frames:
            w.write(f)
    rows = (p / "right_timestamps.csv").read_text().splitlines()
    assert rows[0] == "frame,t_s" and len(rows) == 6
    assert [float(r.split(",")[1]) for r in rows[1:]] == pytest.approx([f.t_s + o for f, o in zip(frames, offsets)])
    c = open_clip(p)
    np.testing.assert_allclose([f.right_offset_s for f in c], offsets, atol=1e-12)
    assert_same_frame(c.frame(3), frames[3])
    from casnav.commands.clip import format_info
    assert c.info()["right_offset_ms"] == pytest.approx({"median": 4.0, "max": 11.0})
    assert "pair:       unsynchronised: the right image 4.0 ms (median), up to 11.0 ms" in format_info(c.info())
    assert "pair:       synchronised" in format_info(open_clip(tmp_path / "sync").info())
    # a short file is named, with what to do
    (p / "right_timestamps.csv").write_text("\n".join(rows[:3]) + "\n")
    with pytest.raises(ClipFormatError, match="right_timestamps.csv: 2 rows but the clip has 5 frames"):
        open_clip(p)


def test_a_failed_unsynchronised_frame_leaves_no_right_capture_time(tmp_path, monkeypatch):
    from dataclasses import replace

    p = tmp_path / "c"
    w = ClipWriter(p, FPS, small_rig())
    w.write(replace(make_frame(0, 4), right_offset_s=0.005))
    real = clipmod.write_atomic
    calls = []

    def fail_at_meta(path, data, fsync):  # the frame's files and lines are written, the commit fails
        calls.append(path)
        if path.name == "meta.json" and len(calls) > 2:
            raise OSError(5, "I/O error")
        real(path, data, fsync)

    monkeypatch.setattr(clipmod, "write_atomic", fail_at_meta)
    with pytest.raises(OSError):
        w.write(replace(make_frame(1, 4), right_offset_s=0.006))
    monkeypatch.setattr(clipmod, "write_atomic", real)
    w.write(replace(make_frame(1, 4), right_offset_s=0.007))
    w.close()
    c = open_clip(p)
    assert len(c) == 2 and len((p / "right_timestamps.csv").read_text().splitlines()) == 3
    np.testing.assert_allclose([f.right_offset_s for f in c], [0.005, 0.007], atol=1e-12)
