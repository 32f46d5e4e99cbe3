"""The evaluation suite: every sim scenario for each seed, rendered once into a cache folder
and reused (``casnav eval --sim-seeds``), so that the tables of the closing notes are one
command at any image size."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Sequence

from casnav.errors import CasnavError
from casnav.sim.scenarios import SCENARIOS

ProgressFactory = Callable[[str], object]  # label -> a progress callable with .close()


def suite_clip_name(scenario: str, seed: int, size: tuple[int, int], seconds: float, fps: float = 15.0) -> str:
    """Folder name of one suite clip, e.g. ``crossing_s201_640x400_15fps_4s``."""
    return f"{scenario}_s{int(seed)}_{int(size[0])}x{int(size[1])}_{fps:g}fps_{seconds:g}s"


def is_complete(path: Path, n_frames: int) -> bool:
    """Whether ``path`` holds a finished sim clip of ``n_frames`` frames (its writer closed, the
    camera poses written last)."""
    try:
        meta = json.loads((path / "meta.json").read_text())
    except (OSError, ValueError):
        return False
    return (not meta.get("recording") and meta.get("frames") == n_frames
            and (path / "gt" / "poses.csv").is_file())


def suite_clips(seeds: Sequence[int], root: str | Path, size: tuple[int, int] = (320, 240), fps: float = 15.0,
                seconds: float = 4.0, scenarios: Sequence[str] = SCENARIOS,
                progress_factory: ProgressFactory | None = None) -> list[Path]:
    """Clip folders of every scenario for each seed (seed by seed, scenarios in order), under
    ``root``; missing or unfinished ones are rendered (an interrupted render is redone). An
    unknown scenario name is the sim's own error."""
    from casnav.sim.render import render_scenario, write_scenario

    if not seeds:
        raise CasnavError("give at least one sim seed (e.g. --sim-seeds 201 202)")
    root = Path(root)
    out = []
    for seed in seeds:
        for name in scenarios:
            path = root / suite_clip_name(name, seed, size, seconds, fps)
            n = render_scenario(name, int(seed), int(size[0]), int(size[1]), fps, seconds).n_frames
            if not is_complete(path, n):
                bar = progress_factory(f"sim {path.name}") if progress_factory else None
                try:
                    write_scenario(name, path, seed=int(seed), width=int(size[0]), height=int(size[1]), fps=fps,
                                   seconds=seconds, progress=bar, overwrite=True)
                finally:
                    if bar is not None:
                        bar.close()
            out.append(path)
    return out
