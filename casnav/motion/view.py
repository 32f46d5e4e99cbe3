"""Whether the camera can see: the motion stage's own judgement, held over time.

A covered lens, darkness, glare or a blank wall in front of the camera still gives frames, but no
track lives long enough to be judged against the background model: KLT fills the image with
corners on the sensor's noise, which fail the forward-backward check, and the motion stage
reports nothing. Without a word, that silence would read as "clear". So each analysed frame is
called *seeing* when at least ``MotionParams.view_min_points`` points were judged (a finite
``MotionEstimate.residual``), and a :class:`ViewMonitor` turns the frames into two status events
with hysteresis in time:

* ``view_blocked`` once the frames have not been seeing for ``view_blocked_after_s``, and again
  every ``view_reminder_s`` while that lasts;
* ``view_clear`` once they have been seeing again for ``view_clear_after_s``.

The first frame of a stream is not judged (no track can be judged before a second frame).
Live use and replay both get the events through ``FrameProcessor``; the live loop plays them as
status sounds, replay writes them to its summary, its video and its sound track.
"""

from __future__ import annotations

import numpy as np

from casnav.motion.params import MotionParams
from casnav.types import MotionEstimate

VIEW_BLOCKED = "view_blocked"
VIEW_CLEAR = "view_clear"
TIME_EPS_S = 1e-6  # slack on the durations: frame times a whole number of periods apart add up inexactly


def seen_points(motion: MotionEstimate) -> int:
    """Points of ``motion`` judged against the background model this frame."""
    return int(np.count_nonzero(np.isfinite(motion.residual)))


class ViewMonitor:
    """Feeds on one ``MotionEstimate`` per analysed frame, in time order (``update``), and says
    when the view becomes blocked or clear. ``blocked``: the current state. Not thread-safe."""

    def __init__(self, params: MotionParams = MotionParams()) -> None:
        self.params = params
        self.reset()

    def reset(self) -> None:
        """Forget the stream (a new clip, a reopened camera): the view counts as clear."""
        self.blocked = False
        self._t_prev: float | None = None
        self._run_start_s: float | None = None  # first frame of the run contrary to the state
        self._alerted_s = 0.0  # time of the last "view_blocked"

    def update(self, motion: MotionEstimate, t_s: float) -> str | None:
        """Take one frame at ``t_s`` (s); returns ``VIEW_BLOCKED``, ``VIEW_CLEAR`` or None."""
        p = self.params
        t = float(t_s)
        if self._t_prev is not None and t < self._t_prev:  # time went back: a new stream
            self.reset()
        first = self._t_prev is None
        self._t_prev = t
        if first:
            return None
        seeing = seen_points(motion) >= p.view_min_points
        if seeing != self.blocked:  # the frame agrees with the state
            self._run_start_s = None
        elif self._run_start_s is None:
            self._run_start_s = t
        if not self.blocked:
            if self._run_start_s is not None and t - self._run_start_s >= p.view_blocked_after_s - TIME_EPS_S:
                self.blocked, self._run_start_s, self._alerted_s = True, None, t
                return VIEW_BLOCKED
            return None
        if self._run_start_s is not None and t - self._run_start_s >= p.view_clear_after_s - TIME_EPS_S:
            self.blocked, self._run_start_s = False, None
            return VIEW_CLEAR
        if p.view_reminder_s > 0 and t - self._alerted_s >= p.view_reminder_s - TIME_EPS_S:
            self._alerted_s = t
            return VIEW_BLOCKED
        return None
