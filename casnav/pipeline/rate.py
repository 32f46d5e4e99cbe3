"""Which frames the pipeline analyses: a source faster than the analysis rate is thinned evenly.

The motion stage counts time in frames (its window, the evidence of a track, the replenishment of
corners, the confirmation of an object), and every one of those counts was tuned on 15 fps clips
(``MotionParams.analysis_fps``). A camera running faster (the OAK-D's 30 fps) would see each
count cover a shorter time: measured on the sim suite, seeds 101+102 at 320x240, 30 fps clips
analysed frame by frame gave object F1 0.700, nearest-object hit rate 0.597 and 25.7 false alarms
per minute, and thinned to 15 fps 0.818 / 0.704 / 9.6 (the README's "Frame rate" gives the other
rates and sizes). So the pipeline analyses
every k-th frame, k = the source rate over the analysis rate, rounded (30 fps: every 2nd; 25 fps:
every 2nd, 12.5 fps; 20 fps or less: every frame), and the skipped frames cost nothing.

The gate decides from the frames' own timestamps, so it serves clips (exact timestamps) and live
cameras (jittery ones, dropped frames) alike: a frame is taken when at least one analysis
interval, less half a source interval, has passed since the last frame taken. The source interval
is the median of the recent gaps between the frames offered.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from casnav.errors import CasnavError

INTERVAL_HISTORY = 9  # gaps between offered frames behind the source-interval estimate (median)


class FrameGate:
    """Chooses the frames to analyse. ``analysis_fps``: frames/s analysed at most (0 = every
    frame). ``take(t_s)`` is called once per offered frame, in time order, with its timestamp in
    seconds; True = analyse it. Not thread-safe: one gate per stream, called from one thread."""

    def __init__(self, analysis_fps: float):
        if not analysis_fps >= 0:
            raise CasnavError(f"analysis_fps must be >= 0 (0 = every frame), got {analysis_fps}")
        self.analysis_fps = float(analysis_fps)
        self.reset()

    def reset(self) -> None:
        """Forget the stream (a reopened camera, a looped clip): the next frame is taken."""
        self._t_prev: float | None = None  # the last offered frame's time, s
        self._t_taken: float | None = None  # the last taken frame's time, s
        self._gaps: deque = deque(maxlen=INTERVAL_HISTORY)
        self.offered = 0
        self.skipped = 0

    def source_interval_s(self) -> float | None:
        """Median gap between the recent offered frames, s (None before the second frame)."""
        return float(np.median(self._gaps)) if self._gaps else None

    def take(self, t_s: float) -> bool:
        t = float(t_s)
        self.offered += 1
        if self._t_prev is not None and t <= self._t_prev:  # time went back: a new stream
            self.reset()
            self.offered = 1
        if self._t_prev is not None:
            self._gaps.append(t - self._t_prev)
        self._t_prev = t
        dt = self.source_interval_s()
        if self.analysis_fps == 0 or self._t_taken is None or dt is None:
            self._t_taken = t
            return True
        if t - self._t_taken >= 1.0 / self.analysis_fps - 0.5 * dt:
            self._t_taken = t
            return True
        self.skipped += 1
        return False
