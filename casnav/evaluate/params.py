"""Parameters of ``casnav eval`` (what counts as an object, a match, a warning)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class EvalParams:
    iou_min: float = 0.3              # a detection matches a GT object when their box IoU >= this
    min_visible_px: int = 100         # GT objects with fewer visible pixels are "don't care"
    max_depth_m: float = 20.0         # GT objects farther than this are "don't care", metres
    warn_range_m: float = 10.0        # warning delay: from a GT object first within this range, m
    approach_speed_mps: float = 0.3   # GT approaching when its range decreases faster than this, m/s
    approach_band_mps: float = 0.15   # GT range rates within ± this of the threshold are not scored
    startup_s: float = 1.0            # nearest-object misses, and the object tp / fp / fn, within this long
                                      # of a clip's first frame are also counted apart: motion needs frames
                                      # before anything can be reported (a live run starts once; every
                                      # clip starts afresh)
    pixel_min_f: float = 0.25         # a mask segment matches a GT segment when their F >= this
