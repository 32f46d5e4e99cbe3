"""The frame gate thins a fast source evenly to the analysis rate, from timestamps alone."""

import numpy as np
import pytest

from casnav.errors import CasnavError
from casnav.pipeline.rate import FrameGate


def taken(fps_source, analysis_fps=15.0, n=60, jitter_s=0.0, seed=0):
    rng = np.random.default_rng(seed)
    gate = FrameGate(analysis_fps)
    t = np.arange(n) / fps_source + rng.uniform(-jitter_s, jitter_s, n)
    return [k for k in range(n) if gate.take(t[k])], gate


@pytest.mark.parametrize("fps, stride", [(30.0, 2), (60.0, 4), (45.0, 3), (15.0, 1), (10.0, 1), (29.97, 2)])
def test_every_kth_frame_where_the_rates_divide(fps, stride):
    kept, gate = taken(fps)
    assert kept == list(range(0, 60, stride))
    assert gate.offered == 60 and gate.skipped == 60 - len(kept)


@pytest.mark.parametrize("fps, pattern", [(25.0, [0, 2, 3, 5, 7, 8, 10]), (20.0, [0, 1, 3, 4, 5, 7, 8, 9, 11])])
def test_the_analysis_rate_where_they_do_not(fps, pattern):
    """25 fps: 3 frames of 5, 20 fps: 3 of 4 -- 15 per second, each the nearest to a tick."""
    kept, _ = taken(fps, n=int(fps * 4))
    assert kept[:len(pattern)] == pattern
    assert len(kept) == 60 and set(np.diff(kept)) == {1, 2}


def test_camera_jitter_does_not_change_the_pattern():
    kept, _ = taken(30.0, jitter_s=0.004, seed=1)  # +-4 ms on a 33 ms interval
    assert kept == list(range(0, 60, 2))


def test_after_a_dropped_frame_the_clock_keeps_its_phase():
    gate = FrameGate(15.0)
    t = [k / 30.0 for k in (0, 1, 2, 3, 5, 6, 7, 8, 9, 10)]  # frame 4 (a tick's) never arrived
    # 5 stands in for it, late; 6 is on the next tick and is taken too; then every other again
    assert [gate.take(x) for x in t] == [True, False, True, False, True, True, False, True, False, True]


def test_a_stalled_camera_resumes_on_its_next_frame():
    gate = FrameGate(15.0)
    t = [k / 30.0 for k in range(4)] + [3600.0 + k / 30.0 for k in range(4)]  # an hour without frames
    assert [gate.take(x) for x in t] == [True, False, True, False, True, False, True, False]


def test_zero_means_every_frame_and_a_new_stream_starts_over():
    kept, gate = taken(30.0, analysis_fps=0.0)
    assert kept == list(range(60)) and gate.skipped == 0
    gate = FrameGate(15.0)
    assert [gate.take(t) for t in (0.0, 1 / 30, 2 / 30)] == [True, False, True]
    assert gate.take(0.0)  # time went back (a looped clip, a restarted camera): taken, counted anew
    assert gate.offered == 1


def test_a_clock_that_does_not_advance_gets_every_frame_analysed():
    gate = FrameGate(15.0)
    assert all(gate.take(5.0) for _ in range(10)) and gate.skipped == 0


def test_a_negative_rate_is_refused():
    with pytest.raises(CasnavError, match="analysis_fps"):
        FrameGate(-1.0)
