"""ViewMonitor: the camera is said to see nothing after a while of frames with nothing judged,
and to see again after a while of frames that are judged, with reminders in between."""

from dataclasses import replace

import numpy as np
import pytest

from casnav.motion.params import MotionParams
from casnav.motion.view import VIEW_BLOCKED, VIEW_CLEAR, ViewMonitor, seen_points
from casnav.types import MotionEstimate

FPS = 15.0
P = MotionParams()


def estimate(judged: int, tracks: int = 300) -> MotionEstimate:
    """A motion estimate of ``tracks`` points of which ``judged`` have a residual."""
    residual = np.full(tracks, np.nan, np.float32)
    residual[:judged] = 0.7
    z = np.zeros(tracks, np.float32)
    return MotionEstimate(points_px=np.zeros((tracks, 2), np.float32), track_ids=np.arange(tracks),
                          depth_m=z, residual=residual, moving_prob=z, moving=np.zeros(tracks, bool))


def run(judged_per_frame, params=P, fps=FPS, t0_s=0.0):
    """[(frame, t_s, event)] of the events raised, and the monitor."""
    mon = ViewMonitor(params)
    out = []
    for i, n in enumerate(judged_per_frame):
        t = t0_s + i / fps
        e = mon.update(estimate(n), t)
        if e is not None:
            out.append((i, round(t, 4), e))
    return out, mon


def test_seen_points_counts_the_judged_ones():
    assert seen_points(estimate(0)) == 0
    assert seen_points(estimate(57)) == 57


def test_a_seeing_stream_raises_nothing_and_the_first_frame_is_not_judged():
    events, mon = run([0] + [P.view_min_points] * 100)  # the first frame never has judged points
    assert events == [] and not mon.blocked


def test_blocked_after_the_time_not_before_and_clear_after_its_own_time():
    good, bad = 200, 0
    n_bad = 30  # 2 s covered
    events, mon = run([good] * 10 + [bad] * n_bad + [good] * 20)
    # the first bad frame is 10 (t = 0.667 s); blocked at the first frame >= 0.5 s later
    k_blocked = 10 + int(np.ceil(P.view_blocked_after_s * FPS - 1e-9))
    k_clear = 10 + n_bad + int(np.ceil(P.view_clear_after_s * FPS - 1e-9))
    assert events == [(k_blocked, round(k_blocked / FPS, 4), VIEW_BLOCKED),
                      (k_clear, round(k_clear / FPS, 4), VIEW_CLEAR)]
    assert not mon.blocked


def test_short_gaps_do_not_block_and_single_good_frames_do_not_clear():
    almost = int(P.view_blocked_after_s * FPS) - 1  # bad runs just shorter than the time
    pattern = ([200] + [5] * almost) * 6
    events, _ = run(pattern)
    assert events == []
    # once blocked, a lone seeing frame every few frames does not clear it
    events, mon = run([200] * 3 + [0] * 15 + ([0, 0, 0, 120] * 5))
    assert [e for _, _, e in events] == [VIEW_BLOCKED] and mon.blocked


def test_a_reminder_while_it_lasts_and_once_without_reminders():
    events, _ = run([200] * 2 + [0] * int(12 * FPS))
    t = [t for _, t, e in events if e == VIEW_BLOCKED]
    assert len(events) == len(t) == 3  # at ~0.6 s, then every 5 s
    assert np.diff(t) == pytest.approx([P.view_reminder_s] * 2, abs=1.01 / FPS)
    events, _ = run([200] * 2 + [0] * int(12 * FPS), replace(P, view_reminder_s=0.0))
    assert [e for _, _, e in events] == [VIEW_BLOCKED]


def test_the_threshold_is_the_parameter():
    n = P.view_min_points
    assert run([200] + [n] * 30)[0] == []
    assert [e for _, _, e in run([200] + [n - 1] * 30)[0]] == [VIEW_BLOCKED]
    assert [e for _, _, e in run([200] + [5] * 30, replace(P, view_min_points=5))[0]] == []


def test_time_going_back_starts_a_new_stream():
    mon = ViewMonitor(P)
    for i in range(20):
        mon.update(estimate(0), i / FPS)
    assert mon.blocked
    assert mon.update(estimate(0), 0.0) is None and not mon.blocked  # a looped clip: its first frame again
    mon.reset()
    assert not mon.blocked


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="view_min_points"):
        MotionParams(view_min_points=0)
    with pytest.raises(ValueError, match="view_blocked_after_s"):
        MotionParams(view_blocked_after_s=-1.0)
