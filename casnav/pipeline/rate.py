"""Which frames the pipeline analyses: of a faster source, the one nearest each tick of a clock.

The motion stage counts time in frames (its window, the evidence of a track, the replenishment of
corners, the confirmation of an object), and every one of those counts was tuned on 15 fps clips
(``MotionParams.analysis_fps``). A camera running faster (the OAK-D's 30 fps) would see each
count cover a shorter time: measured on the sim suite, seeds 101+102 at 320x240, 30 fps clips
analysed frame by frame gave object F1 0.700, nearest-object hit rate 0.597 and 25.7 false alarms
per minute, and thinned to 15 fps 0.818 / 0.704 / 9.6 (the README's "Frame rate" gives the other
rates and sizes). So the pipeline analyses the frame nearest each tick of an ``analysis_fps``
clock and skips the others at no cost: 30 fps, every other frame; 60 fps, every 4th; 25 and 20
fps, 15 frames/s at uneven gaps (3 of 5, 3 of 4), which measured better than an even 12.5 or 20
(seeds 101+102, 320x240, F1 / nearest hit / false alarms per minute / delay: 25 fps 0.814 /
0.732 / 13.9 / 0.52 s against every other frame 0.804 / 0.698 / 13.9 / 0.64 s; 20 fps 0.830 /
0.736 / 10.7 / 0.53 s against every frame 0.792 / 0.691 / 15.0 / 0.50 s); 15 fps or slower,
every frame.

The gate decides from the frames' own timestamps, so it serves clips (exact timestamps) and live
cameras (jittery ones, dropped frames) alike. The clock starts at the first frame; a frame is
taken when it is at most half a source interval before the next tick (or past it), and the ticks
it covers are then used up. The source interval is the median of the recent gaps between the
frames offered. After a dropped frame the clock keeps its phase, so the frame after a late one
may be taken too (33 ms later at 30 fps): the rate stays that of the clock.
"""

from __future__ import annotations

import math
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
        self._tick: float | None = None  # the next tick of the analysis clock, s
        self._gaps: deque = deque(maxlen=INTERVAL_HISTORY)
        self.offered = 0
        self.skipped = 0

    def source_interval_s(self) -> float | None:
        """Median gap between the recent offered frames, s (None before the second frame)."""
        return float(np.median(self._gaps)) if self._gaps else None

    def take(self, t_s: float) -> bool:
        t = float(t_s)
        if self._t_prev is not None and t <= self._t_prev:  # time went back (or stands): a new stream,
            self.reset()  # so a source whose clock does not advance gets every frame analysed
        self.offered += 1
        if self._t_prev is not None:
            self._gaps.append(t - self._t_prev)
        self._t_prev = t
        if self.analysis_fps == 0:
            return True
        period = 1.0 / self.analysis_fps
        if self._tick is None:  # the first frame starts the clock
            self._tick = t + period
            return True
        half = 0.5 * self.source_interval_s()
        if t < self._tick - half:
            self.skipped += 1
            return False
        if self._tick <= t + half:  # the ticks this frame covers are used up
            self._tick += (math.floor((t + half - self._tick) / period) + 1) * period
        return True
