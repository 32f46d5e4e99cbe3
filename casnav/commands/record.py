"""``casnav record SOURCE OUT``: record a camera (or any source) to a clip, nothing else."""

from __future__ import annotations

import sys
import threading

from casnav.commands.run import add_source_arguments, exit_now, setup_logging, stop_on_signals

LOG_EVERY_S = 10.0  # into a log (stderr not a terminal), a progress line per this much recording, s


def register(sub) -> None:
    p = sub.add_parser("record", help="record a stereo camera to a clip folder (crash-safe)")
    add_source_arguments(p)
    p.add_argument("out", help="clip folder to create")
    p.add_argument("--seconds", type=float, help="stop after S seconds (default: Ctrl-C)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing clip in OUT")
    p.add_argument("--min-free-mb", type=float, default=None, help="stop cleanly below this free disk space")
    p.add_argument("-v", "--verbose", action="store_true")
    p.set_defaults(func=run, kernels=True)


def run(args) -> int:
    from casnav.pipeline.params import LiveParams
    from casnav.pipeline.recorder import record_source
    from casnav.sources.spec import open_source

    setup_logging(args.verbose)
    stop = threading.Event()
    min_free = LiveParams().min_free_mb if args.min_free_mb is None else args.min_free_mb

    from casnav.commands.progress import is_terminal

    terminal = is_terminal(sys.stderr)
    next_log_s = [0.0]  # into a log (no terminal): a plain line every LOG_EVERY_S of recording

    def progress(n, t_s):
        if terminal:
            sys.stderr.write(f"\rrecording: {n} frames, {t_s:.1f} s ")
        elif t_s >= next_log_s[0]:
            sys.stderr.write(f"recording: {n} frames, {t_s:.1f} s\n")
            next_log_s[0] = t_s + LOG_EVERY_S
        sys.stderr.flush()

    with stop_on_signals(stop):
        with open_source(args.source, calib=args.calib, paced=args.paced, fps=args.fps) as source:
            summary = record_source(source, args.out, seconds=args.seconds, stop_event=stop,
                                    min_free_mb=min_free, overwrite=args.overwrite, progress=progress)
    if terminal:
        sys.stderr.write("\n")
    print(f"recorded {summary['frames_written']} frames to {summary['path']}"
          + (f" ({summary['dropped']} could not be written in time)" if summary["dropped"] else "")
          + (f"; {summary['stopped_reason']}" if summary["stopped_reason"] else ""))
    rc = 1 if summary["stopped_reason"] else 0
    if stop.signal is not None:
        exit_now(rc)
    return rc
