"""``casnav run SOURCE``: the wearable app (live capture → detection → sound, haptics, recording)."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import signal
import sys
import threading


def register(sub) -> None:
    p = sub.add_parser("run", help="run live on a camera, clip or simulation: sound, haptics, recording")
    add_source_arguments(p, required=False)
    p.add_argument("--config", help="TOML configuration (see `casnav config show`)")
    p.add_argument("--record", metavar="OUT", help="record the stream (clip format) and detections.jsonl into OUT")
    p.add_argument("--overwrite", action="store_true", help="let --record replace an existing clip")
    p.add_argument("--preview", metavar="OUT.mp4", help="write an annotated preview video")
    p.add_argument("--audio-device", metavar="D", help="audio output device name or index (default: system default)")
    p.add_argument("--no-audio", action="store_true", help="no audio stream (sound mapping still runs)")
    p.add_argument("--haptics", metavar="PORT", help="serial port of the vibration belt/wristband")
    p.add_argument("--list-audio-devices", action="store_true", help="list audio output devices and exit")
    p.add_argument("--seconds", type=float, help="stop after S seconds (default: until the end or Ctrl-C)")
    p.add_argument("--faults", metavar="SPEC", help="inject faults for a demo, e.g. 'disconnect@30:2,stall@80:1.5,"
                   "corrupt@50' (frame position @ seconds), 'cover@40:30' (a hand over the lenses for 30 frames)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on the last stdout line")
    p.add_argument("-v", "--verbose", action="store_true", help="log more (reconnects, device details)")
    p.set_defaults(func=run, kernels=True)


def add_source_arguments(p, required: bool = True) -> None:
    p.add_argument("source", nargs=None if required else "?",
                   help="oak:[MXID] | uvc:L,R | sbs:N | clip:PATH | sim:SCENARIO[?seed=..&width=..]")
    p.add_argument("--calib", help="calibration file for uvc:/sbs: cameras (calib/*.yaml)")
    p.add_argument("--paced", action="store_true", help="play clips/sims in real time at their recorded rate")
    p.add_argument("--fps", type=float, help="camera frame rate, or the real-time rate of a clip/sim (implies --paced)")


def setup_logging(verbose: bool = False) -> None:
    logging.basicConfig(level=logging.INFO if verbose else logging.WARNING, stream=sys.stderr,
                        format="casnav: %(message)s")


@contextlib.contextmanager
def stop_on_signals(stop: threading.Event):
    """While active, SIGINT/SIGTERM set ``stop`` (the pipeline then shuts down within ~1 s) and
    ``stop.signal`` records which one arrived."""
    stop.signal = None
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {}

    def handler(signum, _frame):
        logging.getLogger("casnav").warning("%s: stopping", signal.Signals(signum).name)
        stop.signal = signum
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        old[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def status_line(stats) -> None:
    """One self-overwriting progress line on stderr (terminals only)."""
    lat = stats.latency_ms
    p95 = f"{lat['p95']:.0f} ms" if lat.get("p95") is not None else "-"
    sys.stderr.write(f"\r{stats.seconds:6.0f} s  {stats.frames_out} frames ({stats.fps_out:.1f} fps)  "
                     f"{stats.dropped} dropped  latency p95 {p95}  ")
    sys.stderr.flush()


def format_summary(stats) -> str:
    lat, det = stats.latency_ms, stats.detect_latency_ms
    offered = stats.frames_in - stats.skipped  # skipped: thinned to the analysis rate, by design
    pct = 100.0 * stats.dropped / offered if offered > 0 else 0.0
    skipped = f" ({stats.skipped} skipped: faster than the analysis rate)" if stats.skipped else ""
    lines = [f"{stats.frames_in} frames in{skipped}, {stats.frames_out} processed ({stats.fps_out:.1f} fps), "
             f"{stats.dropped} dropped ({pct:.1f} %), {stats.corrupt} corrupt, in {stats.seconds:.1f} s"]
    if lat.get("count"):
        lines.append(f"latency capture->sound  p50 {lat['p50']:.1f} ms  p95 {lat['p95']:.1f} ms  max {lat['max']:.1f} ms")
    if det.get("count"):
        lines.append(f"latency capture->detect p50 {det['p50']:.1f} ms  p95 {det['p95']:.1f} ms  max {det['max']:.1f} ms")
    off = stats.right_offset_ms
    if off:
        lines.append(f"unsynchronised cameras: right image p50 {off['p50']:.1f} ms, max {off['max']:.1f} ms from the "
                     "left; depth is corrected for the head's motion, detection still suffers (a synchronised "
                     "camera is better: see the README)")
    if stats.events:
        lines.append("status: " + ", ".join(f"{e} at {t:.1f} s" for t, e in stats.events))
    if stats.reconnects:
        lines.append(f"camera reconnected {stats.reconnects} time(s)")
    if stats.recorder:
        r = stats.recorder
        lines.append(f"recorded {r['frames_written']} frames to {r['path']} ({r['dropped']} not written)"
                     + (f"; {r['stopped_reason']}" if r["stopped_reason"] else ""))
    if stats.error:
        lines.append(f"error: {stats.error}")
    return "\n".join(lines)


def run(args) -> int:
    from casnav.config import load_config
    from casnav.errors import CasnavError
    from casnav.pipeline.live import run_live
    from casnav.sources.spec import open_source

    setup_logging(args.verbose)
    if args.list_audio_devices:
        from casnav.sound.live import format_devices, list_output_devices

        print(format_devices(list_output_devices()))
        return 0
    if not args.source:
        raise CasnavError("casnav run: give a SOURCE (e.g. oak:, clip:recordings/x, sim:car_approach)")
    config = load_config(args.config)
    stop = threading.Event()
    with stop_on_signals(stop):
        source = open_source(args.source, calib=args.calib, paced=args.paced, fps=args.fps)
        if args.faults:
            from casnav.sources.faults import FaultySource, parse_faults

            source = FaultySource(source, parse_faults(args.faults))
        with source:
            stats = run_live(source, config, record=args.record, preview=args.preview,
                             audio_device=args.audio_device, audio=not args.no_audio,
                             haptics_port=args.haptics, seconds=args.seconds, stop_event=stop,
                             overwrite=args.overwrite, progress=status_line if sys.stderr.isatty() else None)
        if sys.stderr.isatty():
            sys.stderr.write("\n")
    print(format_summary(stats), file=sys.stderr)
    if args.json:
        print(json.dumps(stats.to_json()))
    rc = 1 if stats.error else 0
    if stop.signal is not None:
        exit_now(rc)
    return rc


def exit_now(rc: int) -> None:
    """End the process at once after a stop signal: everything is closed and flushed by now
    (recording, detections, audio), and interpreter teardown of the native libraries (LLVM of
    numba, OpenCV) would otherwise add up to a second to the shutdown."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(rc)
