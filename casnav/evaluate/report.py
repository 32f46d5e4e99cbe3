"""Score a clip's detections against its ground truth; per-clip and overall tables and JSON.

``evaluate_clip(clip, detections_path, masks_dir=None)`` reads the clip's GT (``open_clip``),
``detections.jsonl`` (clip spec v1) and, when present, ``masks/NNNNNN.png``; frames that have a
detection line and ground truth are scored (a replay writes one line per processed frame).
Clips without per-object GT but with GT moving ids (KITTI scene flow: ``obj_map`` at frame 10)
get their GT objects from the ids: box and pixel count of each id, median depth of its pixels from
the GT disparity, centre back-projected at that depth, velocity unknown (NaN; the approaching
flag is then not scored).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import cv2
import numpy as np

from casnav.errors import CasnavError
from casnav.evaluate.object_metrics import (FrameMatch, FrameRecord, ObjectScores, score_objects,
                                            warn_range_entries)
from casnav.evaluate.params import EvalParams
from casnav.evaluate.pixel_metrics import PixelScores, frame_pixel_scores
from casnav.types import GTObject


@dataclass(frozen=True)
class ClipScores:
    """Scores of one clip. pixels: None when there are no masks or no GT moving ids.
    records/matches: per scored frame (for plots)."""

    name: str
    clip_path: str
    objects: ObjectScores
    pixels: PixelScores | None
    records: tuple[FrameRecord, ...]
    matches: tuple[FrameMatch, ...]

    def to_dict(self) -> dict:
        return {"clip": self.name, "path": self.clip_path, "objects": self.objects.to_dict(),
                "pixels": None if self.pixels is None else self.pixels.to_dict()}


def read_detections(path: str | os.PathLike) -> dict[int, dict]:
    """{frame: detection line} of ``detections.jsonl`` (or a folder holding it)."""
    p = Path(path)
    if p.is_dir():
        p = p / "detections.jsonl"
    if not p.is_file():
        raise CasnavError(f"{p}: no detections file; run `casnav replay CLIP --out DIR` first "
                          "or give the folder that holds detections.jsonl")
    out = {}
    for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        try:
            d = json.loads(line)
            frame = int(d["frame"])
            objs = d.get("objects") or []
            for o in objs:
                o["box"] = [float(v) for v in o["box"]]
                int(o["id"]), float(o["depth_m"])
        except (ValueError, KeyError, TypeError) as e:
            raise CasnavError(f"{p}: line {n}: not a detections line of clip spec v1 ({e})") from None
        out[frame] = d
    return out


def objects_from_ids(moving_ids: np.ndarray, disparity_px: np.ndarray | None, rig) -> tuple[GTObject, ...]:
    """GT objects derived from a GT id image (see the module docstring).

    moving_ids: (H, W) uint16, 0 = background.  disparity_px: (H, W) float32 px, NaN = unknown, or None.
    """
    out = []
    for oid in np.unique(moving_ids[moving_ids > 0]).tolist():
        ys, xs = np.nonzero(moving_ids == oid)
        z = float("nan")
        if disparity_px is not None:
            d = disparity_px[ys, xs]
            d = d[np.isfinite(d) & (d > 0)]
            if d.size:
                z = float(rig.f_px * rig.baseline_m / np.median(d))
        u, v = (xs.min() + xs.max() + 1) / 2, (ys.min() + ys.max() + 1) / 2
        pos = ((u - rig.cx) * z / rig.f_px, (v - rig.cy) * z / rig.f_px, z)
        out.append(GTObject(int(oid), (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1),
                            z, tuple(float(c) for c in pos), (float("nan"),) * 3, True, int(xs.size)))
    return tuple(out)


def scored_duration_s(t_s: Sequence[float], fps: float) -> float:
    """The time the scored frames cover, s: their span plus one typical gap between them (the
    median; 1/fps for a single frame), so n consecutive frames cover n/fps and a clip analysed at
    half its frame rate (``casnav.pipeline.rate``) or with dropped frames still covers its length."""
    t = np.asarray(t_s, np.float64)
    if t.size < 2:
        return float(t.size) / fps
    return float(t[-1] - t[0] + np.median(np.diff(t)))


def _gt_objects_between(clip, first: int, last: int):
    """(t_s, GT objects) of every clip frame first..last that has object ground truth."""
    for i in range(first, last + 1):
        objs = clip.gt_objects(i)
        if objs is None:
            gt = clip.frame(i).gt
            if gt is None:
                continue
            objs = gt.objects
            if objs is None and gt.moving_ids is not None:
                objs = objects_from_ids(gt.moving_ids, gt.disparity_px, clip.rig)
            if objs is None:
                continue
        yield float(clip.timestamps[i]), tuple(objs)


def evaluate_clip(clip, detections_path, masks_dir=None, params: EvalParams = EvalParams(),
                  progress: Callable[[int, int], None] | None = None) -> ClipScores:
    """Score one clip. clip: a path ``open_clip`` reads, or an opened clip.
    detections_path: ``detections.jsonl`` or its folder. masks_dir: the masks folder; default
    ``masks/`` next to detections.jsonl when it exists (pixel metrics are skipped without it)."""
    from casnav.io.clip import open_clip

    if isinstance(clip, (str, os.PathLike)):
        clip = open_clip(clip)
    dets = read_detections(detections_path)
    det_dir = Path(detections_path) if Path(detections_path).is_dir() else Path(detections_path).parent
    if masks_dir is None and (det_dir / "masks").is_dir():
        masks_dir = det_dir / "masks"
    frames = sorted(f for f in dets if 0 <= f < len(clip))
    if not frames:
        raise CasnavError(f"{detections_path}: no detection line is for a frame of {clip.path} "
                          f"({len(clip)} frames); were the detections made on another clip?")
    records, pixels = [], None
    for n, i in enumerate(frames):
        gt_objs = clip.gt_objects(i)
        gt = None
        if gt_objs is None or masks_dir is not None:
            gt = clip.frame(i).gt
        if gt_objs is None and gt is not None:
            gt_objs = gt.objects
            if gt_objs is None and gt.moving_ids is not None:
                gt_objs = objects_from_ids(gt.moving_ids, gt.disparity_px, clip.rig)
        if gt_objs is None:  # no ground truth for this frame: not scored
            continue
        d = dets[i]
        records.append(FrameRecord(i, float(clip.timestamps[i]), tuple(gt_objs), tuple(d.get("objects") or []),
                                   None if d.get("nearest") is None else int(d["nearest"])))
        if masks_dir is not None:
            if gt is not None and gt.moving_ids is not None:
                mp = Path(masks_dir) / f"{i:06d}.png"
                pred = cv2.imread(str(mp), cv2.IMREAD_UNCHANGED)
                if pred is None:
                    raise CasnavError(f"{mp}: missing or unreadable mask for frame {i}; re-run the "
                                      "replay, or evaluate without masks")
                if pred.shape != gt.moving_ids.shape:
                    raise CasnavError(f"{mp}: mask is {pred.shape[1]}x{pred.shape[0]} but the clip is "
                                      f"{gt.moving_ids.shape[1]}x{gt.moving_ids.shape[0]}")
                s = frame_pixel_scores(gt.moving_ids, pred, params)
                pixels = s if pixels is None else pixels + s
        if progress is not None:
            progress(n + 1, len(frames))
    if not records:
        raise CasnavError(f"{clip.path}: none of the {len(frames)} frames with detections has ground truth "
                          "(gt/objects.jsonl or gt/moving); evaluation needs ground truth")
    duration = scored_duration_s([r.t_s for r in records], clip.fps)
    entered = None
    if len(frames) < frames[-1] - frames[0] + 1:  # frames without detections (thinned or dropped)
        entered = warn_range_entries(_gt_objects_between(clip, frames[0], frames[-1]), params)
    obj, matches = score_objects(records, duration, params, entered)
    path = Path(clip.path)
    return ClipScores(path.name, str(path), obj, pixels, tuple(records), tuple(matches))


def summarize(scores: list[ClipScores]) -> dict:
    """{"clips": [per-clip dicts], "overall": pooled over clips} (counts pooled, not averaged)."""
    overall_obj = ObjectScores()
    overall_pix = None
    for s in scores:
        overall_obj = overall_obj + s.objects
        if s.pixels is not None:
            overall_pix = s.pixels if overall_pix is None else overall_pix + s.pixels
    return {"clips": [s.to_dict() for s in scores],
            "overall": {"clips": len(scores), "objects": overall_obj.to_dict(),
                        "pixels": None if overall_pix is None else overall_pix.to_dict()}}


OBJECT_COLUMNS = (("F1", "f1", "{:.3f}"), ("P", "precision", "{:.3f}"), ("R", "recall", "{:.3f}"),
                  ("R<=10m", "recall_within_warn_range", "{:.3f}"),
                  ("near", "nearest_hit_rate", "{:.3f}"), ("dZ%", "median_depth_error_rel", "{:.1%}"),
                  ("dV m/s", "median_velocity_error_mps", "{:.2f}"),
                  ("FA/min", "false_alarms_per_min", "{:.2f}"), ("delay", "median_delay_s", "{:.2f}"),
                  ("appr", "approach_accuracy", "{:.3f}"), ("TTC1st", "min_warning_ttc_s", "{:.2f}"))
PIXEL_COLUMNS = (("Fu", "Fu", "{:.3f}"), ("AO", "AO", "{:.3f}"), ("IoUo", "iou_object", "{:.3f}"),
                 ("IoUb", "iou_background", "{:.3f}"))


def format_table(summary: dict) -> str:
    """A fixed-width text table: one row per clip and an overall row (``-`` = undefined)."""
    def cells(row: dict) -> list[str]:
        out = []
        for _, key, fmt in OBJECT_COLUMNS:
            v = row["objects"][key]
            out.append("-" if v is None else fmt.format(v))
        for _, key, fmt in PIXEL_COLUMNS:
            v = None if row["pixels"] is None else row["pixels"][key]
            out.append("-" if v is None else fmt.format(v))
        return out

    names = [c["clip"] for c in summary["clips"]] + ["overall"]
    w0 = max(len(n) for n in names + ["clip"])
    heads = [h for h, _, _ in OBJECT_COLUMNS + PIXEL_COLUMNS]
    lines = ["  ".join([f"{'clip':<{w0}}"] + [f"{h:>7}" for h in heads])]
    for row in summary["clips"] + [dict(summary["overall"], clip="overall")]:
        lines.append("  ".join([f"{row['clip']:<{w0}}"] + [f"{c:>7}" for c in cells(row)]))
    return "\n".join(lines)


def hazard_line(summary: dict) -> str | None:
    """One line on the approaching hazards of all clips (None when no object approached): how
    many, how many were reported while approaching, and their time to contact when first reported."""
    o = summary["overall"]["objects"]
    n = o["approaching_objects"]
    if not n:
        return None
    line = f"approaching objects: {n}, reported while approaching: {n - o['missed_approaching']}"
    if o["missed_approaching"]:
        line += f" (MISSED {o['missed_approaching']})"
    if o["min_warning_ttc_s"] is not None:
        line += (f"; time to contact when first reported: worst {o['min_warning_ttc_s']:.2f} s, "
                 f"median {o['median_warning_ttc_s']:.2f} s")
    return line


def nearest_line(summary: dict, params: EvalParams = EvalParams()) -> str | None:
    """One line on why the nearest-object hit rate of all clips is what it is (None when it missed
    no frame): its misses by kind, and how many fell into the clips' start-up (``startup_s``),
    with the rate after it."""
    o = summary["overall"]["objects"]
    misses = o["nearest_miss_nothing"] + o["nearest_miss_others"] + o["nearest_miss_ranked"]
    if not misses:
        return None
    line = (f"nearest-object misses: {misses} of {o['nearest_frames']} frames (nothing reported "
            f"{o['nearest_miss_nothing']}, others but not it {o['nearest_miss_others']}, it but another "
            f"named nearest {o['nearest_miss_ranked']}); {o['startup_nearest_misses']} in the first "
            f"{params.startup_s:g} s of a clip")
    if o["nearest_hit_rate_after_startup"] is not None:
        line += f", hit rate after it {o['nearest_hit_rate_after_startup']:.3f}"
    return line


def startup_line(summary: dict, params: EvalParams = EvalParams()) -> str | None:
    """One line on the object metrics after the clips' start-up (``startup_s``): F1, P and R
    over the later frames, and how many of the misses fell into the start-up (None when no
    frame after it is scored)."""
    o = summary["overall"]["objects"]
    if o["f1_after_startup"] is None:
        return None
    return (f"after the first {params.startup_s:g} s of each clip: F1 {o['f1_after_startup']:.3f} "
            f"(P {_fmt(o['precision_after_startup'])}, R {_fmt(o['recall_after_startup'])}); "
            f"{o['startup_fn']} of the {o['fn']} missed object-frames and {o['startup_fp']} of the "
            f"{o['fp']} false ones fell into the start-up")


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.3f}"


def scores_text(summary: dict) -> str:
    """What the commands print of a summary: the table, the object metrics after the start-up,
    then the hazard line when any approached and the nearest-object line when it missed any
    frame."""
    lines = [format_table(summary), startup_line(summary), hazard_line(summary), nearest_line(summary)]
    return "\n".join(x for x in lines if x)
