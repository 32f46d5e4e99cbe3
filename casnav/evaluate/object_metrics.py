"""Object and warning metrics of detections (``detections.jsonl``) against GT objects.

Definitions (all per processed frame; ``EvalParams`` holds the named thresholds):

* **Counted GT objects**: ``moving`` is true, ``visible_px >= min_visible_px`` and
  ``depth_m <= max_depth_m``. Other *moving* GT objects (tiny or far) are **don't care**. Static GT
  objects are background: a detection on one is a false positive.
* **Matching**: detections and GT objects (counted and don't care) are matched one-to-one,
  greedily by decreasing box IoU, when IoU >= ``iou_min`` (0.3). A detection matched to a counted
  object is a TP, one matched to a don't-care object is ignored, an unmatched one is an FP; an
  unmatched counted object is an FN. Precision, recall and F1 pool TP/FP/FN over frames.
* **GT range rate** of an object: d|position_m|/dt from its positions in consecutive frames (central
  difference; one-sided at the ends of its track), i.e. relative to the wearer, as the detector's
  ``approaching``. GT approaching: range rate < -``approach_speed_mps``; GT TTC = range / closing speed.
* **Approaching-flag accuracy**: over TPs whose detection has a velocity (not null) and whose GT
  range rate is known and not within ± ``approach_band_mps`` of the threshold (ambiguous cases).
* **Nearest-object hit rate**: over frames with at least one counted object, the fraction in which
  the detection named by ``nearest`` is matched to the GT most urgent object (approaching ones by
  GT TTC, then the others by range, as ``casnav.objects.ranking``). Each miss is one of: nothing
  reported; other objects reported but not the GT most urgent one; the GT most urgent one
  reported but another named ``nearest``. Misses within ``startup_s`` of the clip's first
  processed frame are also counted apart (and the frames there), so the rate after the start-up
  can be read off too.
* **Depth error**: |depth_det - depth_gt| / depth_gt over TPs (GT depth: median of visible pixels).
* **Velocity error**: |velocity_det - velocity_gt| (m/s, both relative to the ground, in the camera
  frame) over TPs whose detection reports a velocity; reported as the median.
* **False alarms**: an FP run = consecutive processed frames in which the same detection id is a
  FP; false alarms per minute = number of runs / clip duration in minutes.
* **Recall within the warning range**: recall over the counted GT objects with depth ≤
  ``warn_range_m`` (the objects a wearer must hear about; far ones weigh as much in the overall
  recall).
* **Delay**: per GT object, from the first frame in which it is counted and within
  ``warn_range_m`` (or the clip's first frame, if it already is) to its first TP at or after
  that frame, seconds; objects never detected after entering are counted as missed warnings.
* **Warning lead time** (of approaching hazards): per GT object that is counted and GT
  approaching in at least one frame, its GT TTC in the first frame in which it is both GT
  approaching and a TP: the time the wearer has left when first told of it. Objects that approach
  but are never detected while they do are **missed approaching hazards**. Reported: the median
  and the minimum over objects (the minimum is the worst case a wearer met).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from casnav.evaluate.params import EvalParams
from casnav.objects.ranking import urgency_key
from casnav.objects.tracking import box_iou
from casnav.types import GTObject


@dataclass(frozen=True)
class FrameRecord:
    """Input of one processed frame: GT objects and the detection line (``detections.jsonl`` dict)."""

    frame: int
    t_s: float
    gt: tuple[GTObject, ...]
    detections: tuple[dict, ...]
    nearest: int | None


@dataclass(frozen=True)
class FrameMatch:
    """Matching of one frame. matches: (gt id, det id, IoU); fp: det ids; fn: counted GT ids;
    counted: counted GT ids; gt_nearest: id of the GT most urgent object or None; nearest_hit: bool
    or None when no object is counted."""

    frame: int
    t_s: float
    counted: tuple[int, ...]
    matches: tuple[tuple[int, int, float], ...]
    fp: tuple[int, ...]
    fn: tuple[int, ...]
    ignored: tuple[int, ...]
    gt_nearest: int | None
    nearest_hit: bool | None


def counted_objects(gt: Sequence[GTObject], params: EvalParams = EvalParams()) -> tuple[list, list]:
    """(counted, don't care) GT objects of one frame, as defined in the module docstring."""
    counted, dont_care = [], []
    for o in gt:
        if not o.moving:
            continue
        if o.visible_px >= params.min_visible_px and not o.depth_m > params.max_depth_m:  # NaN: unknown, kept
            counted.append(o)
        else:
            dont_care.append(o)
    return counted, dont_care


def gt_range_rates(frames: Sequence[FrameRecord]) -> dict[tuple[int, int], float]:
    """{(frame index in ``frames``, GT id): range rate m/s} from consecutive GT positions."""
    tracks: dict[int, list[tuple[int, float, float]]] = {}
    for k, fr in enumerate(frames):
        for o in fr.gt:
            tracks.setdefault(o.id, []).append((k, fr.t_s, math.sqrt(sum(v * v for v in o.position_m))))
    out = {}
    for gid, seq in tracks.items():
        for n, (k, t, r) in enumerate(seq):
            prev = seq[n - 1] if n > 0 and seq[n - 1][0] == k - 1 else None
            nxt = seq[n + 1] if n + 1 < len(seq) and seq[n + 1][0] == k + 1 else None
            a, b = prev or (k, t, r), nxt or (k, t, r)
            if b[1] > a[1] and math.isfinite(a[2]) and math.isfinite(b[2]):
                out[(k, gid)] = (b[2] - a[2]) / (b[1] - a[1])
    return out


def _range_m(o: GTObject) -> float:
    """Distance of a GT object from the camera, m (inf when its position is unknown)."""
    rng = math.sqrt(sum(v * v for v in o.position_m))
    return rng if math.isfinite(rng) else math.inf


def match_frame(fr: FrameRecord, rates: dict[int, float], params: EvalParams = EvalParams()) -> FrameMatch:
    """Match one frame (``rates``: {GT id: range rate m/s} of this frame)."""
    counted, dont_care = counted_objects(fr.gt, params)
    gts = [(o, True) for o in counted] + [(o, False) for o in dont_care]
    pairs = []
    for gi, (o, _) in enumerate(gts):
        for dj, d in enumerate(fr.detections):
            iou = box_iou(o.box, d["box"])
            if iou >= params.iou_min:
                pairs.append((iou, gi, dj))
    pairs.sort(key=lambda x: -x[0])
    used_g, used_d = set(), set()
    matches, ignored = [], []
    for iou, gi, dj in pairs:
        if gi in used_g or dj in used_d:
            continue
        used_g.add(gi)
        used_d.add(dj)
        o, is_counted = gts[gi]
        if is_counted:
            matches.append((o.id, int(fr.detections[dj]["id"]), float(iou)))
        else:
            ignored.append(int(fr.detections[dj]["id"]))
    fp = tuple(int(d["id"]) for dj, d in enumerate(fr.detections) if dj not in used_d)
    fn = tuple(o.id for gi, (o, c) in enumerate(gts) if c and gi not in used_g)
    gt_nearest = None
    if counted:
        def key(o):
            rate = rates.get(o.id)
            rng = _range_m(o)
            appr = rate is not None and rate < -params.approach_speed_mps
            return urgency_key(appr, rng / -rate if appr else None, rng), o.id
        gt_nearest = min(counted, key=key).id
    hit = None
    if gt_nearest is not None:
        hit = any(g == gt_nearest and d == fr.nearest for g, d, _ in matches) and fr.nearest is not None
    return FrameMatch(fr.frame, fr.t_s, tuple(o.id for o in counted), tuple(matches), fp, fn,
                      tuple(ignored), gt_nearest, hit)


@dataclass(frozen=True)
class ObjectScores:
    """Counts and samples of one clip (or pooled); metrics are properties, None when undefined."""

    frames: int = 0
    duration_s: float = 0.0
    tp: int = 0
    fp: int = 0
    fn: int = 0
    nearest_frames: int = 0
    nearest_hits: int = 0
    false_alarms: int = 0
    approach_scored: int = 0
    approach_correct: int = 0
    missed_warnings: int = 0
    depth_errors_rel: tuple[float, ...] = ()
    velocity_errors_mps: tuple[float, ...] = ()  # |reported - GT| ground velocity of matches that report one, m/s
    delays_s: tuple[float, ...] = ()
    warn_range_counted: int = 0     # counted GT object-frames within warn_range_m
    warn_range_tp: int = 0          # ... of them matched by a detection
    warning_ttcs_s: tuple[float, ...] = ()  # per approaching GT object: its GT TTC when first detected approaching, s
    missed_approaching: int = 0     # approaching GT objects never detected while they approach
    nearest_miss_nothing: int = 0   # nearest misses: frames with nothing reported
    nearest_miss_others: int = 0    # ... with other objects reported, the GT most urgent one not
    nearest_miss_ranked: int = 0    # ... with it reported but another named nearest
    startup_nearest_frames: int = 0  # nearest frames within startup_s of the clip's first frame
    startup_nearest_misses: int = 0  # ... and misses among them
    startup_tp: int = 0             # tp, fp and fn of the frames within startup_s of the clip's first frame
    startup_fp: int = 0
    startup_fn: int = 0

    def __add__(self, o: "ObjectScores") -> "ObjectScores":
        """Pooled scores: every field is a count, a duration or a tuple of samples, so each adds."""
        return ObjectScores(*(getattr(self, f.name) + getattr(o, f.name) for f in fields(self)))

    @property
    def precision(self):
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else None

    @property
    def recall(self):
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else None

    @property
    def recall_within_warn_range(self):
        return self.warn_range_tp / self.warn_range_counted if self.warn_range_counted else None

    @property
    def f1(self):
        d = 2 * self.tp + self.fp + self.fn
        return 2 * self.tp / d if d else None

    @property
    def precision_after_startup(self):
        """Precision, recall and F1 over the frames after each clip's start-up (``startup_s``):
        the steady state, without the frames in which an object in view from a clip's first frame
        cannot yet have been found (the motion window, the evidence and the confirmation fill)."""
        tp, fp = self.tp - self.startup_tp, self.fp - self.startup_fp
        return tp / (tp + fp) if tp + fp else None

    @property
    def recall_after_startup(self):
        tp, fn = self.tp - self.startup_tp, self.fn - self.startup_fn
        return tp / (tp + fn) if tp + fn else None

    @property
    def f1_after_startup(self):
        tp = self.tp - self.startup_tp
        d = 2 * tp + self.fp - self.startup_fp + self.fn - self.startup_fn
        return 2 * tp / d if d else None

    @property
    def nearest_hit_rate(self):
        return self.nearest_hits / self.nearest_frames if self.nearest_frames else None

    @property
    def nearest_hit_rate_after_startup(self):
        """The nearest-object hit rate over the frames after each clip's start-up (``startup_s``)."""
        n = self.nearest_frames - self.startup_nearest_frames
        misses = self.nearest_frames - self.nearest_hits - self.startup_nearest_misses
        return (n - misses) / n if n else None

    @property
    def false_alarms_per_min(self):
        return self.false_alarms / (self.duration_s / 60) if self.duration_s > 0 else None

    @property
    def median_depth_error_rel(self):
        return float(np.median(self.depth_errors_rel)) if self.depth_errors_rel else None

    @property
    def median_velocity_error_mps(self):
        return float(np.median(self.velocity_errors_mps)) if self.velocity_errors_mps else None

    @property
    def median_delay_s(self):
        return float(np.median(self.delays_s)) if self.delays_s else None

    @property
    def median_warning_ttc_s(self):
        return float(np.median(self.warning_ttcs_s)) if self.warning_ttcs_s else None

    @property
    def min_warning_ttc_s(self):
        return float(min(self.warning_ttcs_s)) if self.warning_ttcs_s else None

    @property
    def approach_accuracy(self):
        return self.approach_correct / self.approach_scored if self.approach_scored else None

    def to_dict(self) -> dict:
        r = (lambda v: None if v is None else round(float(v), 4))
        return {"precision": r(self.precision), "recall": r(self.recall), "f1": r(self.f1),
                "tp": self.tp, "fp": self.fp, "fn": self.fn,
                "recall_within_warn_range": r(self.recall_within_warn_range),
                "warn_range_counted": self.warn_range_counted,
                "nearest_hit_rate": r(self.nearest_hit_rate), "nearest_frames": self.nearest_frames,
                "nearest_miss_nothing": self.nearest_miss_nothing, "nearest_miss_others": self.nearest_miss_others,
                "nearest_miss_ranked": self.nearest_miss_ranked,
                "startup_nearest_frames": self.startup_nearest_frames,
                "startup_nearest_misses": self.startup_nearest_misses,
                "nearest_hit_rate_after_startup": r(self.nearest_hit_rate_after_startup),
                "f1_after_startup": r(self.f1_after_startup),
                "precision_after_startup": r(self.precision_after_startup),
                "recall_after_startup": r(self.recall_after_startup),
                "startup_tp": self.startup_tp, "startup_fp": self.startup_fp, "startup_fn": self.startup_fn,
                "median_depth_error_rel": r(self.median_depth_error_rel),
                "median_velocity_error_mps": r(self.median_velocity_error_mps),
                "false_alarms": self.false_alarms, "false_alarms_per_min": r(self.false_alarms_per_min),
                "median_delay_s": r(self.median_delay_s), "warnings": len(self.delays_s),
                "missed_warnings": self.missed_warnings,
                "median_warning_ttc_s": r(self.median_warning_ttc_s), "min_warning_ttc_s": r(self.min_warning_ttc_s),
                "approaching_objects": len(self.warning_ttcs_s) + self.missed_approaching,
                "missed_approaching": self.missed_approaching,
                "approach_accuracy": r(self.approach_accuracy), "approach_scored": self.approach_scored,
                "frames": self.frames, "duration_s": round(self.duration_s, 3)}


def warn_range_entries(gt_frames: Sequence[tuple[float, Sequence[GTObject]]],
                       params: EvalParams = EvalParams()) -> dict[int, float]:
    """GT id -> the first time, s, it is counted (``counted_objects``) within ``warn_range_m``;
    gt_frames: (t_s, GT objects) of consecutive clip frames, in time order."""
    out: dict[int, float] = {}
    for t_s, gt in gt_frames:
        counted, _ = counted_objects(gt, params)
        for o in counted:
            if o.depth_m <= params.warn_range_m and o.id not in out:
                out[o.id] = float(t_s)
    return out


def score_objects(frames: Sequence[FrameRecord], duration_s: float,
                  params: EvalParams = EvalParams(),
                  entered_s: dict[int, float] | None = None) -> tuple[ObjectScores, list[FrameMatch]]:
    """Score a clip's processed frames (in time order); ``duration_s``: the time they cover, s.
    ``entered_s``: GT id -> time it first came within ``warn_range_m``, s, read off every frame
    of the clip (``warn_range_entries``: a clip analysed at a lower rate than it was recorded
    has frames without detections, where an object may come within range); None = from
    ``frames``. Only objects counted within range in ``frames`` have a delay either way."""
    rates = gt_range_rates(frames)
    by_frame: dict[int, dict[int, float]] = {}
    for (k, gid), v in rates.items():
        by_frame.setdefault(k, {})[gid] = v
    matches = [match_frame(fr, by_frame.get(k, {}), params) for k, fr in enumerate(frames)]
    tp = sum(len(m.matches) for m in matches)
    fp = sum(len(m.fp) for m in matches)
    fn = sum(len(m.fn) for m in matches)
    in_startup = [fr.t_s - frames[0].t_s < params.startup_s for fr in frames] if frames else []
    startup_counts = [sum(len(getattr(m, k)) for m, st in zip(matches, in_startup) if st)
                      for k in ("matches", "fp", "fn")]
    near = [m.nearest_hit for m in matches if m.nearest_hit is not None]
    miss_kinds = [0, 0, 0]  # nothing reported, others reported, reported but not named nearest
    startup_n = startup_miss = 0
    for fr, startup, m in zip(frames, in_startup, matches):
        if m.nearest_hit is None:
            continue
        startup_n += startup
        if m.nearest_hit:
            continue
        startup_miss += startup
        if not fr.detections:
            miss_kinds[0] += 1
        elif any(g == m.gt_nearest for g, _, _ in m.matches):
            miss_kinds[2] += 1
        else:
            miss_kinds[1] += 1
    # false-alarm runs: a det id FP in consecutive frames counts once
    runs, prev_fp = 0, set()
    for m in matches:
        cur = set(m.fp)
        runs += len(cur - prev_fp)
        prev_fp = cur
    depth_err, vel_err, appr_n, appr_ok, warn_n, warn_tp = [], [], 0, 0, 0, 0
    approached, warned_ttc = set(), {}  # approaching GT ids; GT id -> GT TTC when first detected approaching
    for k, (fr, m) in enumerate(zip(frames, matches)):
        gt_by_id = {o.id: o for o in fr.gt}
        det_by_id = {int(d["id"]): d for d in fr.detections}
        closing = {gid: -rates[k, gid] for gid in m.counted
                   if rates.get((k, gid)) is not None and rates[k, gid] < -params.approach_speed_mps}
        approached.update(closing)
        for gid, _, _ in m.matches:
            if gid in closing and gid not in warned_ttc:
                warned_ttc[gid] = _range_m(gt_by_id[gid]) / closing[gid]
        in_range = {gid for gid in m.counted if gt_by_id[gid].depth_m <= params.warn_range_m}
        warn_n += len(in_range)
        warn_tp += sum(1 for gid, _, _ in m.matches if gid in in_range)
        for gid, did, _ in m.matches:
            g, d = gt_by_id[gid], det_by_id[did]
            if math.isfinite(g.depth_m) and g.depth_m > 0:
                depth_err.append(abs(float(d["depth_m"]) - g.depth_m) / g.depth_m)
            if d.get("velocity_mps") is not None and np.all(np.isfinite(g.velocity_mps)):
                vel_err.append(float(np.linalg.norm(np.subtract(d["velocity_mps"], g.velocity_mps))))
            rate = rates.get((k, gid))
            if d.get("velocity_mps") is None or rate is None:
                continue
            if abs(rate + params.approach_speed_mps) < params.approach_band_mps:
                continue
            appr_n += 1
            appr_ok += bool(d.get("approaching")) == (rate < -params.approach_speed_mps)
    # delays
    delays = []
    entered: dict[int, float] = {}
    detected: set[int] = set()
    for fr, m in zip(frames, matches):
        counted_ids = set(m.counted)
        for o in fr.gt:
            if o.id in counted_ids and o.depth_m <= params.warn_range_m and o.id not in entered:
                entered[o.id] = fr.t_s if entered_s is None else min(fr.t_s, entered_s.get(o.id, fr.t_s))
        for gid, _, _ in m.matches:
            if gid in entered and gid not in detected:
                detected.add(gid)
                delays.append(fr.t_s - entered[gid])
    missed = len(set(entered) - detected)
    scores = ObjectScores(frames=len(frames), duration_s=float(duration_s), tp=tp, fp=fp, fn=fn,
                          nearest_frames=len(near), nearest_hits=int(sum(near)), false_alarms=runs,
                          approach_scored=appr_n, approach_correct=appr_ok, missed_warnings=missed,
                          depth_errors_rel=tuple(depth_err),
                          velocity_errors_mps=tuple(vel_err), delays_s=tuple(delays),
                          warn_range_counted=warn_n, warn_range_tp=warn_tp,
                          warning_ttcs_s=tuple(v for v in warned_ttc.values() if math.isfinite(v)),
                          missed_approaching=len(approached - set(warned_ttc)),
                          nearest_miss_nothing=miss_kinds[0], nearest_miss_others=miss_kinds[1],
                          nearest_miss_ranked=miss_kinds[2], startup_nearest_frames=startup_n,
                          startup_nearest_misses=startup_miss, startup_tp=startup_counts[0],
                          startup_fp=startup_counts[1], startup_fn=startup_counts[2])
    return scores, matches
