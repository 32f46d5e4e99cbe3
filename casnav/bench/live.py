"""``casnav bench live SOURCE --fps F --seconds S [--json]``: the live pipeline, paced at F fps.

A clip or simulation is replayed at F frames/s whatever its own rate (looping if it is shorter
than S). As in ``casnav run``, a throwaway processor warms up first (numba kernels load or
compile), so the run measures the steady state. The last stdout line is JSON with ``frames_in``,
``frames_out``, ``skipped``, ``dropped``, ``fps_out`` and ``latency_ms`` {p50, p95, max} (capture ->
sound update). A simulation is rendered at F fps, so it is thinned to the analysis rate as a
camera of that rate would be (``MotionParams.analysis_fps``; its ``skipped`` frames are apart from
the ``dropped`` ones, whose percentage is of the rest); a clip keeps its recorded times, so a 15
fps clip paced faster is analysed frame by frame. ``--config`` with ``[motion] analysis_fps = 0``
analyses every frame of either.
"""

from __future__ import annotations

import json
import sys
import threading

def register(bsub) -> None:
    p = bsub.add_parser("live", help="live pipeline paced at --fps: drops, throughput, latency")
    p.add_argument("source", help="clip:PATH | sim:SCENARIO[?width=..] | oak: | uvc:L,R | sbs:N")
    p.add_argument("--fps", type=float, required=True, help="frame rate the source is paced at")
    p.add_argument("--seconds", type=float, default=10.0, help="length of the measured run (default 10)")
    p.add_argument("--config", help="TOML configuration")
    p.add_argument("--calib", help="calibration file for uvc:/sbs:")
    p.add_argument("--audio", action="store_true", help="also open the audio device (default: mapping only)")
    p.add_argument("--json", action="store_true", help="(the JSON line is always printed last)")
    p.set_defaults(func=run)


def _looping(spec: str) -> str:
    """A clip loops (runs as long as asked) and is decoded up front (costs no PNG decoding while
    measured, like a camera)."""
    if spec.startswith("clip:"):
        for opt in ("loop=1", "preload=1"):
            if opt.split("=")[0] + "=" not in spec:
                spec += ("&" if "?" in spec else "?") + opt
    return spec


def bench_live(spec: str, fps: float, seconds: float, config=None, *, calib=None, audio: bool = False,
               stop_event: threading.Event | None = None, progress=None) -> dict:
    """Run the live pipeline on ``spec`` paced at ``fps`` for ``seconds``; returns the JSON summary."""
    from casnav.config import Config
    from casnav.pipeline.live import run_live
    from casnav.sources.spec import open_source

    cfg = config if config is not None else Config()
    spec = _looping(spec)
    if spec.startswith("sim:") and "seconds=" not in spec:
        spec += ("&" if "?" in spec else "?") + f"seconds={seconds + 1.0:g}"
    with open_source(spec, calib=calib, fps=fps, progress=progress) as src:
        stats = run_live(src, cfg, audio=audio, seconds=seconds, stop_event=stop_event)
        size = list(src.rig.image_size) if src.rig is not None else None
    out = stats.to_json()
    offered = stats.frames_in - stats.skipped  # (a source faster than the analysis rate is thinned)
    drop_pct = 100.0 * stats.dropped / offered if offered > 0 else 0.0
    out = {"source": spec, "size": size, "fps_in": fps, "frames_in": out["frames_in"],
           "frames_out": out["frames_out"], "skipped": out["skipped"], "dropped": out["dropped"],
           "dropped_pct": round(drop_pct, 2),
           "fps_out": out["fps_out"], "latency_ms": {k: out["latency_ms"].get(k) for k in ("p50", "p95", "max")},
           "detect_latency_ms": {k: out["detect_latency_ms"].get(k) for k in ("p50", "p95", "max")},
           "corrupt": out["corrupt"], "events": out["events"], "seconds": out["seconds"], "error": out["error"]}
    return out


def run(args) -> int:
    from casnav.commands.run import setup_logging, stop_on_signals
    from casnav.config import load_config

    setup_logging(False)
    stop = threading.Event()
    print(f"bench live: {args.source} paced at {args.fps:g} fps for {args.seconds:g} s (warming up first)",
          file=sys.stderr)
    with stop_on_signals(stop):
        out = bench_live(args.source, args.fps, args.seconds, load_config(args.config), calib=args.calib,
                         audio=args.audio, stop_event=stop)
    lat = out["latency_ms"]
    print(f"{out['frames_in']} in, {out['skipped']} skipped, {out['frames_out']} out ({out['fps_out']} fps), "
          f"{out['dropped']} dropped "
          f"({out['dropped_pct']} %), latency p50 {lat['p50']} ms, p95 {lat['p95']} ms, max {lat['max']} ms",
          file=sys.stderr)
    print(json.dumps(out))
    return 1 if out["error"] else 0
