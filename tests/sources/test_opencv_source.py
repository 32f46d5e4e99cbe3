import cv2
import numpy as np
import pytest

from casnav.rig import Rig
from casnav.sources.opencv_source import PairingBuffer
from casnav.sources.spec import open_source

W, H = 96, 64


def test_pairing_matches_nearest_timestamps_and_reports_the_error():
    pb = PairingBuffer(max_error_s=0.010, keep=8)
    # left at 30 fps; right offset by +3 ms with one right frame missing (t=0.0667) and jitter
    for i in range(6):
        pb.push("left", i / 30, f"L{i}")
    for i in (0, 1, 3, 4, 5):
        pb.push("right", i / 30 + 0.003, f"R{i}")
    pairs = []
    while (p := pb.pop()) is not None:
        pairs.append((p[1], p[3]))
    assert pairs == [("L0", "R0"), ("L1", "R1"), ("L3", "R3"), ("L4", "R4"), ("L5", "R5")]
    assert pb.unpaired == 1
    s = pb.errors_ms.summary()
    assert s["count"] == 5 and s["p50"] == pytest.approx(3.0) and s["max"] == pytest.approx(3.0)


def test_pairing_waits_for_a_partner_that_may_still_come():
    pb = PairingBuffer(max_error_s=0.010)
    pb.push("left", 1.000, "L")
    pb.push("right", 0.950, "Rold")
    assert pb.pop() is None and pb.unpaired == 0      # the right camera is just late
    pb.push("right", 1.004, "R")
    assert pb.pop()[1:] == ("L", 1.004, "R")


def _video(path, frames):
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 15.0, frames[0].shape[1::-1])
    assert vw.isOpened()
    for f in frames:
        vw.write(f)
    vw.release()


def _textures(n, w, h, seed=1):
    rng = np.random.default_rng(seed)
    base = cv2.resize(rng.integers(0, 256, (h // 4, w // 4), dtype=np.uint8), (w, h), interpolation=cv2.INTER_CUBIC)
    # the same image in every frame: grabber threads read files as fast as they can and keep only
    # the newest images, so which frames pair up is timing-dependent; the content must not be
    return [cv2.cvtColor(base, cv2.COLOR_GRAY2BGR) for i in range(n)]


def _calib(tmp_path):
    K = np.array([[80.0, 0, W / 2], [0, 80.0, H / 2], [0, 0, 1]])
    D1, D2 = np.array([[-0.05, 0, 0, 0, 0]]), np.zeros((1, 5))
    R, T = cv2.Rodrigues(np.array([0.0, 0.01, 0.0]))[0], np.array([-0.075, 0.0, 0.0])
    rig = Rig.rectify_calibration((W, H), K, D1, K.copy(), D2, R, T)
    path = tmp_path / "calib.yaml"
    rig.save(path)
    return rig, path


def test_two_cameras_are_paired_and_rectified(tmp_path):
    rig, calib = _calib(tmp_path)
    frames = _textures(8, W, H)
    _video(tmp_path / "l.avi", frames)
    _video(tmp_path / "r.avi", frames)
    # files are read as fast as possible, not at a camera's clock: allow any pairing error
    with open_source(f"uvc:{tmp_path / 'l.avi'},{tmp_path / 'r.avi'}?max_pair_error_ms=5000", calib=calib) as src:
        assert src.rig.is_rectified and src.rig.image_size == (W, H) and src.clock_is_monotonic
        got = list(src)
        assert 1 <= len(got) <= 8
        for f in got:
            assert f.left.shape == (H, W) and f.left.dtype == np.uint8
        # the frames were remapped with the calibration's rectification maps
        raw = cv2.cvtColor(cv2.imdecode(cv2.imencode(".jpg", frames[0])[1], cv2.IMREAD_COLOR), cv2.COLOR_BGR2GRAY)
        ref_l, _ = rig.rectify(raw, raw)
        assert np.mean(np.abs(got[0].left.astype(int) - ref_l.astype(int))) < 6
        assert not np.array_equal(got[0].left, raw)
        assert [f.index for f in got] == list(range(len(got)))
        pe = src.pairing_error_ms
        assert pe["count"] == len(got) and 0.0 <= pe["p50"] <= pe["max"] <= 5000.0
        # each frame carries its right image's own capture time, for the unsynchronised-pair correction
        offsets_ms = [abs(f.right_offset_s) * 1e3 for f in got]
        assert max(offsets_ms) == pytest.approx(pe["max"], abs=0.01)  # (the meter rounds)


def test_side_by_side_camera_is_split_in_halves(tmp_path):
    left = _textures(5, W, H, seed=2)
    right = _textures(5, W, H, seed=3)
    _video(tmp_path / "sbs.avi", [np.hstack([a, b]) for a, b in zip(left, right)])
    with open_source(f"sbs:{tmp_path / 'sbs.avi'}", raw=True) as src:
        got = list(src)
    assert 1 <= len(got) <= 5 and src.rig is None
    g = lambda im: cv2.cvtColor(im, cv2.COLOR_BGR2GRAY).astype(int)  # noqa: E731
    for f, a, b in zip(got, left, right):
        assert np.mean(np.abs(f.left.astype(int) - g(a))) < 8
        assert np.mean(np.abs(f.right.astype(int) - g(b))) < 8
    assert src.pairing_error_ms["max"] == 0.0
    assert all(f.right_offset_s == 0.0 for f in got)  # one camera: a synchronised pair


def test_missing_camera_is_a_clear_error(tmp_path):
    from casnav.errors import DeviceError

    with pytest.raises(DeviceError, match="cannot open camera"):
        open_source(f"sbs:{tmp_path / 'none.avi'}", raw=True)


def test_an_unrectified_calibration_is_rectified_on_open(tmp_path):
    from dataclasses import replace

    rig, _ = _calib(tmp_path)
    raw = replace(rig, R1=None, R2=None, P1=None, P2=None, Q=None)
    raw.save(tmp_path / "raw.yaml")
    _video(tmp_path / "sbs.avi", [np.hstack([a, a]) for a in _textures(3, W, H)])
    with open_source(f"sbs:{tmp_path / 'sbs.avi'}", calib=tmp_path / "raw.yaml") as src:
        assert src.rig.is_rectified and src.rig.f_px == pytest.approx(rig.f_px)
        assert len(list(src)) >= 1
