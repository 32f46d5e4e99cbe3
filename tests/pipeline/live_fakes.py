"""Small stand-ins for the live pipeline's collaborators (sources, processor, audio), shared by
tests/pipeline and tests/sources. They behave like the real ones at the interface: a processor
that takes time without holding the GIL, an audio output that records what it was given."""

from __future__ import annotations

import threading
import time

import numpy as np

from casnav.rig import Rig
from casnav.sources.base import SourceBase, pace
from casnav.types import FrameResult, StereoFrame, TrackedObject

W, H = 64, 48


def small_rig(w: int = W, h: int = H) -> Rig:
    return Rig.from_rectified(50.0, w / 2, h / 2, 0.075, w, h)


def make_frames(n: int, fps: float = 30.0, w: int = W, h: int = H, seed: int = 0) -> list[StereoFrame]:
    rng = np.random.default_rng(seed)
    return [StereoFrame(i, i / fps, rng.integers(0, 256, (h, w), dtype=np.uint8),
                        rng.integers(0, 256, (h, w), dtype=np.uint8)) for i in range(n)]


class ListSource(SourceBase):
    """Frames from a list (or an endless stream when ``frames`` is None), optionally paced."""

    def __init__(self, frames, fps: float = 30.0, paced: bool = True, rig=None):
        self.frames = frames
        self.fps = fps
        self.paced = paced
        self.rig = rig if rig is not None else small_rig()
        self.name = "list"
        self.closed = False
        self._it = None

    def _gen(self):
        if self.frames is not None:
            yield from self.frames
            return
        template = make_frames(1, self.fps)[0]
        i = 0
        while not self.closed:
            yield StereoFrame(i, i / self.fps, template.left, template.right)
            i += 1

    def __iter__(self):
        if self._it is None:
            g = self._gen()
            self._it = pace(g, self.fps, stop=lambda: self.closed) if self.paced else g
        return self._it

    def reopen(self):
        pass

    def close(self):
        self.closed = True


def fake_objects(frame: StereoFrame) -> tuple[TrackedObject, ...]:
    """A deterministic 'detection' computed from the image content."""
    m = float(frame.left.mean())
    return (TrackedObject(1, (0, 0, 8, 8), 1.0 + m / 64.0, (0.0, 0.0, 1.0 + m / 64.0), None,
                          bool(int(m) % 2), None, 0.9),)


class SleepProcessor:
    """Takes ``cost_s`` per frame (sleeping, i.e. without the GIL, like a numba kernel)."""

    def __init__(self, cost_s: float = 0.005):
        self.cost_s = cost_s
        self.indices = []

    def process(self, frame: StereoFrame) -> FrameResult:
        time.sleep(self.cost_s)
        self.indices.append(frame.index)
        objs = fake_objects(frame)
        return FrameResult(frame.index, frame.t_s, objs, objs[0].id, self.cost_s * 1e3, {})


class TagMapper:
    def update(self, objects, t_s):
        return ("scene", t_s, len(objects))


class RecordingAudio:
    def __init__(self, fail_submit: bool = False):
        self.scenes, self.events = [], []
        self.fail_submit = fail_submit
        self.lock = threading.Lock()

    def submit(self, scene):
        if self.fail_submit:
            raise OSError("audio device vanished")
        with self.lock:
            self.scenes.append(scene)

    def status(self, event):
        with self.lock:
            self.events.append(str(event))


class TwoStageSleepProcessor(SleepProcessor):
    """Like SleepProcessor, split as FrameProcessor is: ``depth_stage`` then ``motion_stage``,
    each taking its own time (sleeping); ``process`` takes their sum."""

    def __init__(self, depth_s: float, motion_s: float):
        super().__init__(depth_s + motion_s)
        self.depth_s, self.motion_s = depth_s, motion_s

    def depth_stage(self, frame: StereoFrame):
        time.sleep(self.depth_s)
        return ("depth of", frame.index), self.depth_s * 1e3

    def motion_stage(self, frame: StereoFrame, depth, depth_ms: float) -> FrameResult:
        assert depth == ("depth of", frame.index)
        time.sleep(self.motion_s)
        self.indices.append(frame.index)
        objs = fake_objects(frame)
        return FrameResult(frame.index, frame.t_s, objs, objs[0].id, self.cost_s * 1e3,
                           {"depth": depth_ms, "motion": self.motion_s * 1e3})
