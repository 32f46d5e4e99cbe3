"""A synthetic street scenario (``casnav.sim``) as a source, with ground truth on every frame."""

from __future__ import annotations

from typing import Iterator

from casnav.sources.base import SourceBase, pace
from casnav.types import StereoFrame

SIM_DEFAULTS = {"seed": 0, "width": 320, "height": 240, "fps": 15.0, "seconds": 4.0, "right_delay_ms": 0.0}


class SimSource(SourceBase):
    """Frames of ``casnav.sim.render_scenario(scenario, seed, width, height, fps, seconds)``;
    right_delay_ms: the right camera captures this much later (``SimParams.right_time_offset_s``).

    paced: release frames at the scenario's fps in real time. Rendering is slower than real time,
    so a paced source renders the whole scenario first (``progress(i, n)`` is called per frame).
    """

    def __init__(self, scenario: str, *, seed: int = 0, width: int = 320, height: int = 240,
                 fps: float = 15.0, seconds: float = 4.0, right_delay_ms: float = 0.0, paced: bool = False,
                 progress=None) -> None:
        from dataclasses import replace

        from casnav.sim.params import SimParams
        from casnav.sim.render import render_scenario  # lazy: the renderer compiles numba kernels

        self.scenario = scenario
        params = replace(SimParams(), right_time_offset_s=float(right_delay_ms) / 1e3)
        self.sim = render_scenario(scenario, seed=int(seed), width=int(width), height=int(height),
                                   fps=float(fps), seconds=float(seconds), params=params)
        self.name = f"sim:{scenario}?seed={seed}&width={width}&height={height}" + (
            f"&right_delay_ms={right_delay_ms:g}" if right_delay_ms else "")
        self.rig = self.sim.rig
        self.fps = float(fps)
        self.seconds = float(seconds)
        self.paced = bool(paced)
        self.clock_is_monotonic = False
        self._closed = False
        self._frames_cache: list[StereoFrame] | None = None
        self._progress = progress
        self._it: Iterator[StereoFrame] | None = None
        if self.paced:
            self.prerender()

    def prerender(self) -> list[StereoFrame]:
        """Render every frame now (kept in memory); returns them."""
        if self._frames_cache is None:
            n = int(round(self.seconds * self.fps))
            out = []
            for i, f in enumerate(self.sim.frames()):
                out.append(f)
                if self._progress is not None:
                    self._progress(i + 1, n)
            self._frames_cache = out
        return self._frames_cache

    def __iter__(self) -> Iterator[StereoFrame]:
        if self._it is None:
            if self.paced:
                self._it = pace(iter(self.prerender()), self.fps, stop=lambda: self._closed)
            else:
                self._it = iter(self.sim.frames())
        return self._it

    def reopen(self) -> None:
        pass

    def close(self) -> None:
        self._closed = True
