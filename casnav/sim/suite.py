"""The evaluation suite: every sim scenario for each seed, rendered once into a cache folder
and reused (``casnav eval --sim-seeds``), so that the tables of the closing notes are one
command at any image size. ``renderer``: "street" (the main simulator, ``casnav.sim.render``)
or "planar" (the second renderer, ``casnav.sim.planar``: scenes the method was not tuned on)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Sequence

from casnav.errors import CasnavError
from casnav.sim.scenarios import SCENARIOS

ProgressFactory = Callable[[str], object]  # label -> a progress callable with .close()
RENDERERS = ("street", "planar")


def suite_clip_name(scenario: str, seed: int, size: tuple[int, int], seconds: float, fps: float = 15.0,
                    renderer: str = "street") -> str:
    """Folder name of one suite clip, e.g. ``crossing_s201_640x400_15fps_4s`` (the planar
    renderer's with a ``planar_`` prefix)."""
    prefix = "" if renderer == "street" else f"{renderer}_"
    return f"{prefix}{scenario}_s{int(seed)}_{int(size[0])}x{int(size[1])}_{fps:g}fps_{seconds:g}s"


def is_complete(path: Path, n_frames: int, renderer: str = "street") -> bool:
    """Whether ``path`` holds a finished sim clip of ``n_frames`` frames (its writer closed; the
    main simulator's with its camera poses, written last)."""
    try:
        meta = json.loads((path / "meta.json").read_text())
    except (OSError, ValueError):
        return False
    return (not meta.get("recording") and meta.get("frames") == n_frames
            and (renderer != "street" or (path / "gt" / "poses.csv").is_file()))


def suite_clips(seeds: Sequence[int], root: str | Path, size: tuple[int, int] = (320, 240), fps: float = 15.0,
                seconds: float = 4.0, scenarios: Sequence[str] | None = None,
                progress_factory: ProgressFactory | None = None, renderer: str = "street") -> list[Path]:
    """Clip folders of every scenario (default: all of the renderer's) for each seed (seed by
    seed, scenarios in order), under ``root``; missing or unfinished ones are rendered (an
    interrupted render is redone). An unknown scenario name is the renderer's own error."""
    if renderer == "street":
        from casnav.sim.render import render_scenario as render, write_scenario as write
        names = SCENARIOS
    elif renderer == "planar":
        from casnav.sim.planar import PLANAR_SCENARIOS as names, render_planar as render, write_planar as write
    else:
        raise CasnavError(f"unknown sim renderer {renderer!r}; one of {', '.join(RENDERERS)}")
    if not seeds:
        raise CasnavError("give at least one sim seed (e.g. --sim-seeds 201 202)")
    root = Path(root)
    out = []
    for seed in seeds:
        for name in (names if scenarios is None else scenarios):
            path = root / suite_clip_name(name, seed, size, seconds, fps, renderer)
            n = max(1, int(round(seconds * fps)))
            if not is_complete(path, n, renderer):
                render(name, int(seed), int(size[0]), int(size[1]), fps, seconds)  # (checks the arguments first)
                bar = progress_factory(f"sim {path.name}") if progress_factory else None
                try:
                    write(name, path, seed=int(seed), width=int(size[0]), height=int(size[1]), fps=fps,
                          seconds=seconds, progress=bar, overwrite=True)
                finally:
                    if bar is not None:
                        bar.close()
            out.append(path)
    return out
