"""Parameters of the live pipeline (threads, queues, resilience, recording)."""

from __future__ import annotations

from dataclasses import dataclass

from casnav.params_check import require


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

    def __post_init__(self) -> None:
        """Refuse values the live loop cannot use when the configuration is read, not when the
        live loop starts its threads (``LatestQueue`` refuses a size below 1 too); a TOML file's
        mistakes are reported with the file and section."""
        checks = (
            (min(self.capture_queue_size, self.stage_queue_size, self.output_queue_size,
                 self.record_queue_size) >= 1, "queue sizes must be >= 1"),
            (self.frame_timeout_s > 0, f"frame_timeout_s must be > 0, got {self.frame_timeout_s}"),
            (self.reconnect_interval_s >= 0, f"reconnect_interval_s must be >= 0, got {self.reconnect_interval_s}"),
            (self.reconnect_max_attempts >= 0,
             f"reconnect_max_attempts must be >= 0 (0 = never give up), got {self.reconnect_max_attempts}"),
            (self.overload_window_frames >= 1,
             f"overload_window_frames must be >= 1, got {self.overload_window_frames}"),
            (0 <= self.recover_drop_ratio < self.overload_drop_ratio <= 1,
             "LiveParams needs 0 <= recover_drop_ratio < overload_drop_ratio <= 1"),
            (self.shutdown_timeout_s > 0, f"shutdown_timeout_s must be > 0, got {self.shutdown_timeout_s}"),
            (self.poll_interval_s > 0, f"poll_interval_s must be > 0, got {self.poll_interval_s}"),
            (self.latency_window >= 1, f"latency_window must be >= 1, got {self.latency_window}"),
            (self.min_free_mb >= 0, f"min_free_mb must be >= 0, got {self.min_free_mb}"),
            (self.preview_fps >= 0, f"preview_fps must be >= 0 (0 = every result), got {self.preview_fps}"),
        )
        require("LiveParams", checks)
