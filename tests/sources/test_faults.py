import time

import numpy as np
import pytest

from casnav.errors import DeviceError
from casnav.sources.base import CorruptFrame, SourceLost, check_frame
from casnav.sources.faults import Corrupt, Cover, Disconnect, FaultySource, Stall, corrupt_frame, parse_faults
from tests.pipeline.live_fakes import ListSource, make_frames


def test_disconnect_refuses_reopen_until_the_device_is_back():
    t = [0.0]
    src = FaultySource(ListSource(make_frames(10), paced=False), [Disconnect(3, 1.0)], clock=lambda: t[0])
    got = []
    with pytest.raises(SourceLost):
        for f in src:
            got.append(f.index)
    assert got == [0, 1, 2]
    with pytest.raises(SourceLost):
        next(iter(src))                    # still down: iterating does not silently continue
    t[0] = 0.5
    with pytest.raises(DeviceError):
        src.reopen()
    t[0] = 1.01
    src.reopen()
    assert [f.index for f in src] == [4, 5, 6, 7, 8, 9]  # frame 3 was lost with the unplug
    assert src.injected == {"disconnect": 1, "stall": 0, "corrupt": 0, "covered": 0, "reopen_refused": 1}


def test_stall_delays_and_corrupt_breaks_the_frame():
    src = FaultySource(ListSource(make_frames(6), paced=False), [Stall(2, 0.2), Corrupt(4, "size")])
    t = []
    frames = []
    for f in src:
        t.append(time.monotonic())
        frames.append(f)
    assert len(frames) == 6 and t[2] - t[1] >= 0.19
    with pytest.raises(CorruptFrame):
        check_frame(frames[4], (64, 48))
    for f in frames[:4] + frames[5:]:
        check_frame(f, (64, 48))


@pytest.mark.parametrize("kind", ["shape", "size", "dtype"])
def test_every_corruption_is_caught_by_the_frame_check(kind):
    f = make_frames(1)[0]
    check_frame(f, (64, 48))
    with pytest.raises(CorruptFrame, match="frame 0"):
        check_frame(corrupt_frame(f, kind), (64, 48))


def test_frame_check_rejects_nonfinite_time_and_missing_images():
    from dataclasses import replace

    f = make_frames(1)[0]
    with pytest.raises(CorruptFrame, match="timestamp"):
        check_frame(replace(f, t_s=float("nan")))
    with pytest.raises(CorruptFrame, match="missing"):
        check_frame(replace(f, right=None))
    with pytest.raises(CorruptFrame):
        check_frame(replace(f, left=np.zeros((48, 64, 4), np.uint8)))


def test_bad_corruption_kind():
    with pytest.raises(ValueError):
        Corrupt(1, "melted")


def test_parse_faults_for_demos():
    from casnav.errors import CasnavError
    from casnav.sources.faults import parse_faults

    assert parse_faults("disconnect@30:2, stall@80:1.5,corrupt@50,corrupt@51:dtype") == [
        Disconnect(30, 2.0), Stall(80, 1.5), Corrupt(50, "shape"), Corrupt(51, "dtype")]
    for bad in ("unplug@3:1", "stall@x:1", "disconnect@3", "corrupt@4:melted"):
        with pytest.raises(CasnavError, match="bad fault"):
            parse_faults(bad)


def test_cover_blanks_both_lenses_for_its_frames_only():
    frames = make_frames(10)
    src = FaultySource(ListSource(frames, paced=False), [Cover(3, 4, level_dn=3.0)])
    got = list(src)
    assert [f.index for f in got] == list(range(10))
    for f, orig in zip(got, frames):
        for img, o in ((f.left, orig.left), (f.right, orig.right)):
            assert img.shape == o.shape and img.dtype == o.dtype
            if 3 <= f.index < 7:
                assert abs(float(img.mean()) - 3.0) < 0.5 and 0.5 < float(img.std()) < 4.0
            else:
                np.testing.assert_array_equal(img, o)
    assert not np.array_equal(got[3].left, got[3].right)  # each lens its own noise
    assert src.injected["covered"] == 4
    with pytest.raises(ValueError, match="frames >= 1"):
        Cover(3, 0)


def test_parse_faults_reads_a_cover():
    assert parse_faults("cover@40:30") == [Cover(40, 30)]
    assert parse_faults("stall@2:0.5,cover@40:30:3") == [Stall(2, 0.5), Cover(40, 30, 3.0)]
    from casnav.errors import CasnavError
    with pytest.raises(CasnavError, match="cover@40"):
        parse_faults("cover@40")
