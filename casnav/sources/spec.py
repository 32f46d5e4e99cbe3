"""One parser for source strings: ``open_source("oak:", "uvc:0,1", "sbs:0", "clip:PATH", "sim:NAME")``.

Forms (options after ``?`` as ``key=value`` joined by ``&``):
  oak:[MXID][?width=640&height=400&disparity=1]   OAK-D via depthai
  uvc:L,R                                         two UVC cameras (indices or video files)
  sbs:N                                           one side-by-side UVC camera
  clip:PATH[?loop=1&preload=1]                    a recorded clip (or KITTI folder)
  sim:SCENARIO[?seed=0&width=320&height=240&fps=15&seconds=4&right_delay_ms=0]   a synthetic scenario
                                                  (right_delay_ms: an unsynchronised right camera)
"""

from __future__ import annotations

from urllib.parse import parse_qsl

from casnav.errors import CasnavError
from casnav.sources.base import FrameSource

KINDS = ("oak", "uvc", "sbs", "clip", "sim")
USAGE = ("expected oak:[MXID], uvc:LEFT,RIGHT, sbs:N, clip:PATH or sim:SCENARIO[?seed=N&width=W&height=H"
         "&fps=F&seconds=S&right_delay_ms=MS]")
_OPTIONS = {
    "oak": {"width": int, "height": int, "disparity": "bool"},
    "uvc": {"max_pair_error_ms": float},
    "sbs": {},
    "clip": {"loop": "bool", "preload": "bool"},
    "sim": {"seed": int, "width": int, "height": int, "fps": float, "seconds": float, "right_delay_ms": float},
}


class SourceSpecError(CasnavError):
    """A source string that cannot be parsed."""

    exit_code = 2


def parse_source(spec: str) -> tuple[str, str, dict]:
    """(kind, target, options) of a source string; SourceSpecError naming the string otherwise."""
    if not isinstance(spec, str) or ":" not in spec:
        raise SourceSpecError(f"bad source {spec!r}: {USAGE}")
    kind, rest = spec.split(":", 1)
    kind = kind.strip().lower()
    if kind not in KINDS:
        raise SourceSpecError(f"bad source {spec!r}: unknown kind {kind!r}; {USAGE}")
    target, query = (rest.split("?", 1) + [""])[:2] if "?" in rest else (rest, "")
    options = {}
    for key, value in parse_qsl(query, keep_blank_values=True, strict_parsing=False):
        conv = _OPTIONS[kind].get(key)
        if conv is None:
            known = ", ".join(_OPTIONS[kind]) or "none"
            raise SourceSpecError(f"bad source {spec!r}: unknown option {key!r} for {kind}: (known: {known})")
        try:
            if conv == "bool":
                if value.lower() not in ("1", "0", "true", "false", "yes", "no"):
                    raise ValueError(value)
                options[key] = value.lower() in ("1", "true", "yes")
            else:
                options[key] = conv(value)
        except ValueError:
            raise SourceSpecError(f"bad source {spec!r}: option {key}={value!r} is not a valid "
                                  f"{'boolean' if conv == 'bool' else conv.__name__}") from None
    if query and not options and "=" not in query:
        raise SourceSpecError(f"bad source {spec!r}: options must be key=value pairs joined by '&'")
    if kind in ("clip", "sim") and not target:
        raise SourceSpecError(f"bad source {spec!r}: {kind}: needs a {'path' if kind == 'clip' else 'scenario name'}")
    if kind == "uvc":
        parts = [p.strip() for p in target.split(",")]
        if len(parts) != 2 or not all(parts):
            raise SourceSpecError(f"bad source {spec!r}: uvc: needs two cameras, e.g. uvc:0,1")
    if kind == "sbs" and (not target.strip() or "," in target):
        raise SourceSpecError(f"bad source {spec!r}: sbs: needs one camera, e.g. sbs:0")
    return kind, target.strip(), options


def open_source(spec: str, *, calib=None, paced: bool = False, raw: bool = False,
                fps: float | None = None, progress=None) -> FrameSource:
    """Open the source named by ``spec`` (see module docstring).

    calib: calibration file for uvc/sbs cameras. paced: clips and sims in real time (at their
    recorded rate, or at ``fps``). raw: unrectified frames, ``rig`` None (uvc/sbs/oak).
    fps: camera frame rate, or the pacing rate of a clip/sim (implies paced).
    progress: callable(i, n) while a paced sim pre-renders.
    """
    kind, target, opts = parse_source(spec)
    if kind == "oak":
        from casnav.sources.depthai_source import OAK_SIZE, DepthaiSource
        size = (opts.get("width", OAK_SIZE[0]), opts.get("height", OAK_SIZE[1]))
        return DepthaiSource(target or None, fps=fps, size=size, raw=raw,
                             disparity=opts.get("disparity", False))
    if kind in ("uvc", "sbs"):
        from casnav.sources.opencv_source import MAX_PAIR_ERROR_S, OpenCVStereoSource
        devices = tuple(p.strip() for p in target.split(","))
        err = opts.get("max_pair_error_ms")
        return OpenCVStereoSource(devices, calib=calib, raw=raw, fps=fps,
                                  max_pair_error_s=MAX_PAIR_ERROR_S if err is None else err / 1e3)
    if kind == "clip":
        from pathlib import Path

        from casnav.sources.clip_source import ClipSource
        if not Path(target).exists():
            raise SourceSpecError(f"source {spec!r}: clip folder {target} does not exist")
        return ClipSource(target, paced=paced, fps=fps, loop=opts.get("loop", False),
                          preload=opts.get("preload", False))
    from casnav.sources.sim_source import SIM_DEFAULTS, SimSource
    try:
        from casnav.sim.scenarios import SCENARIOS
    except ImportError:
        SCENARIOS = None
    if SCENARIOS is not None and target not in SCENARIOS:
        raise SourceSpecError(f"bad source {spec!r}: unknown scenario {target!r}; "
                              f"known: {', '.join(SCENARIOS)}")
    args = dict(SIM_DEFAULTS, **opts)
    if fps:
        args["fps"] = float(fps)
        paced = True
    return SimSource(target, paced=paced, progress=progress, **args)
