"""Parameters of the live pipeline (threads, queues, resilience, recording)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class LiveParams:
    capture_queue_size: int = 1        # frames waiting for processing (newest kept, older dropped)
    # depth of the next frame runs (own thread) while KLT, motion and objects finish this one:
    # throughput set by the slower of the two halves instead of their sum; same results
    pipelined: bool = True
    stage_queue_size: int = 1          # frames with depth waiting for the motion stage (newest kept)
    output_queue_size: int = 2         # results waiting per output thread (sound, haptics, preview)
    record_queue_size: int = 64        # frames waiting for the recorder thread (drops counted)
    frame_timeout_s: float = 1.0       # no frame for this long -> "camera lost" status
    reconnect_interval_s: float = 0.5  # wait between attempts to reopen a lost camera
    reconnect_max_attempts: int = 0    # give up after this many failed reopen attempts (0 = never)
    overload_window_frames: int = 30   # captured frames over which the drop ratio is judged
    overload_drop_ratio: float = 0.25  # drop ratio above which "cannot keep up" is signalled
    recover_drop_ratio: float = 0.05   # drop ratio below which "recovered" is signalled
    shutdown_timeout_s: float = 1.0    # total time allowed for threads to stop on SIGINT/SIGTERM
    poll_interval_s: float = 0.05      # how often blocked threads check the stop flag
    latency_window: int = 10000        # latency samples kept for the percentiles
    min_free_mb: float = 200.0         # the recorder stops cleanly below this much free disk
    preview_fps: float = 10.0          # frame rate of the annotated preview video (0 = every result)
