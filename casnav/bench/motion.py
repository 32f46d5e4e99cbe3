"""``casnav bench motion``: per-frame cost of the motion stage (KLT tracking + MLESAC background
model + evidence) at 320×240 with up to 500 tracks, on one core, plus the objects stage when it
exists; and, since the frames are synthetic with ground truth, the per-point precision/recall of
each background model on them.

Frames (a sim scenario, GT disparity as the depth map, and the right image, which the stage
takes as the pipeline passes it) are rendered before timing. Each model
runs over the same frames, round-robin per repeat so machine noise hits all alike; times are
medians over frames and repeats. The baseline, timed in the same process, is plain OpenCV
pyramidal LK (forward only, OpenCV defaults) on the same frames and points: the ratios say what
the stage costs relative to the cheapest possible tracker. A second yardstick times the stage's
own LK alone (forward and backward with its window, levels and criteria, on 500 corners, one
pyramid per frame: ``casnav.motion.lucas_kanade``), beside OpenCV's ``calcOpticalFlowPyrLK``
doing the same in the same loop: the part of the cost target that no change to the rest of the
stage can remove, and what it was before the stage had its own LK. The
bench's corners (4 px apart) keep ~410 of 500 tracks alive on the default scene; the
``stereo6dof-dense`` row carries all 500 (weaker corners, 3 px apart, topped up every frame they
fall 5 % short), which is what the issue's cost target names.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from casnav.motion.params import MODELS, MotionParams

TARGET_MS = 5.0  # issue 4: tracking + MLESAC (+ objects) per frame at 320x240, 500 tracks, one core
BENCH_CORNER_SPACING_PX = 4.0  # corner spacing for the benchmark (default 7 px holds ~300-430 at 320x240)
# the "dense" row carries ``max_tracks`` (the sim scene keeps ~410 of 500 alive at the settings
# above): weaker corners also count, lie closer, and are topped up once 5 % of the tracks are lost
DENSE_CORNER_SPACING_PX = 3.0
DENSE_CORNER_QUALITY = 0.001
DENSE_REPLENISH_BELOW = 0.95
DENSE = "stereo6dof-dense"


def sim_frames(scenario: str, seed: int, seconds: float, width: int = 320, height: int = 240,
               progress=None):
    """(rig, [(gray (H,W) uint8, t_s, DepthMap, moving_ids (H,W) uint16, right gray (H,W) uint8)])
    of a sim scenario, with its exact disparity as the depth map."""
    from casnav.sim import render_scenario
    from casnav.types import DepthMap

    clip = render_scenario(scenario, seed=seed, width=width, height=height, seconds=seconds)
    rig = clip.rig
    fB = np.float32(rig.f_px * rig.baseline_m)
    out = []
    for i, f in enumerate(clip.frames()):
        d = f.gt.disparity_px.astype(np.float32)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = fB / d
        left = f.left if f.left.ndim == 2 else cv2.cvtColor(f.left, cv2.COLOR_BGR2GRAY)
        right = f.right if f.right.ndim == 2 else cv2.cvtColor(f.right, cv2.COLOR_BGR2GRAY)
        out.append((left, f.t_s, DepthMap(d, z, np.full_like(d, np.nan), np.isfinite(d).astype(np.float32)),
                    f.gt.moving_ids, right))
        if progress:
            progress(i + 1, clip.n_frames)
    return rig, out


def _objects_stage():
    try:
        from casnav.objects.stage import ObjectTracker
    except ImportError:
        return None
    return ObjectTracker


def run_model(rig, frames, params: MotionParams, seed: int = 0, with_objects: bool = True) -> dict:
    """One pass over frames: per-frame ms of track, classify, objects; point scores; track counts."""
    from casnav.motion.scoring import PointScores
    from casnav.motion.tracker import MotionTracker

    mt = MotionTracker(rig, params, seed=seed)
    Obj = _objects_stage() if with_objects else None
    ot = Obj(rig, seed=seed) if Obj is not None else None
    t_track, t_cls, t_obj, n_tracks = [], [], [], []
    scores = PointScores()
    for gray, t_s, depth, ids, right in frames:
        t0 = time.perf_counter()
        mt.track(gray, t_s, right)
        t1 = time.perf_counter()
        est = mt.classify(depth)
        t2 = time.perf_counter()
        if ot is not None:
            ot.update(est, depth, t_s)
        t3 = time.perf_counter()
        t_track.append((t1 - t0) * 1e3)
        t_cls.append((t2 - t1) * 1e3)
        t_obj.append((t3 - t2) * 1e3)
        n_tracks.append(len(est.track_ids))
        scores.add(est, ids)
    return {"track_ms": t_track, "classify_ms": t_cls, "objects_ms": t_obj if ot is not None else None,
            "tracks": n_tracks, "scores": scores.as_dict()}


def baseline_lk(frames, max_corners: int) -> list[float]:
    """ms per frame of OpenCV LK (defaults, forward only) on corners of the previous frame."""
    out = []
    for (a, *_), (b, *_) in zip(frames[:-1], frames[1:]):
        p = cv2.goodFeaturesToTrack(a, max_corners, 0.01, BENCH_CORNER_SPACING_PX)
        if p is None:
            continue
        t0 = time.perf_counter()
        cv2.calcOpticalFlowPyrLK(a, b, p, None)
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def round_trip_lk(frames, params: MotionParams) -> tuple[list[float], list[float]]:
    """ms per frame of the stage's own tracking call pattern alone: LK forward and then backward
    (the forward-backward check) with the stage's window, levels and stopping criteria, on up to
    ``max_tracks`` corners of the previous frame picked as the dense row picks them. Two lists:
    the stage's LK (``casnav.motion.lucas_kanade``: one pyramid built per frame, used by both
    passes) and, on the same points in the same loop, OpenCV's ``calcOpticalFlowPyrLK`` (which
    builds the pyramids on each call), the baseline it replaced. The part of the stage's cost that
    is LK's, whatever the rest of the stage does."""
    from casnav.motion import lucas_kanade

    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, params.lk_max_iterations, params.lk_epsilon_px)
    lk = dict(winSize=(params.lk_window_px, params.lk_window_px), maxLevel=params.lk_levels, criteria=crit)
    ours, opencv = [], []
    prev = None
    for (a, *_), (b, *_) in zip(frames[:-1], frames[1:]):
        if prev is None:
            prev = lucas_kanade.build_pyramid(a, params.lk_window_px, params.lk_levels)
        p = cv2.goodFeaturesToTrack(a, params.max_tracks, DENSE_CORNER_QUALITY, DENSE_CORNER_SPACING_PX)
        if p is None:
            prev = None
            continue
        t0 = time.perf_counter()
        nxt = lucas_kanade.build_pyramid(b, params.lk_window_px, params.lk_levels)
        q, _ = lucas_kanade.track(prev, nxt, p, params.lk_max_iterations, params.lk_epsilon_px)
        lucas_kanade.track(nxt, prev, q, params.lk_max_iterations, params.lk_epsilon_px)
        t1 = time.perf_counter()
        q, _, _ = cv2.calcOpticalFlowPyrLK(a, b, p, None, **lk)
        cv2.calcOpticalFlowPyrLK(b, a, q, None, **lk)
        opencv.append((time.perf_counter() - t1) * 1e3)
        ours.append((t1 - t0) * 1e3)
        prev = nxt
    return ours, opencv


def run_bench(scenario: str = "car_approach", seed: int = 1, seconds: float = 3.0, repeat: int = 3,
              max_tracks: int = 500, threads: int = 1, progress=None, size: tuple[int, int] = (320, 240)) -> dict:
    """Time both models (and the objects stage) on a rendered sim scenario of ``size`` (W, H) px
    (the cost target is stated at 320x240; 640x400 is the OAK-D's native size). See module doc."""
    import numba

    prev_cv, prev_nb = cv2.getNumThreads(), numba.get_num_threads()
    cv2.setNumThreads(threads)
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        rig, frames = sim_frames(scenario, seed, seconds, int(size[0]), int(size[1]), progress=progress)
        # corners packed closer than the default so that the image holds ``max_tracks`` tracks
        # (the cost target is stated for 500)
        base = MotionParams(max_tracks=max_tracks, corner_min_distance_px=BENCH_CORNER_SPACING_PX)
        params = {m: replace(base, model=m) for m in MODELS}
        params[DENSE] = replace(base, model="stereo6dof", corner_min_distance_px=DENSE_CORNER_SPACING_PX,
                                corner_quality=DENSE_CORNER_QUALITY, replenish_below=DENSE_REPLENISH_BELOW)
        for p in params.values():  # warm-up: numba cache load / compile
            run_model(rig, frames[:4], p, seed)
        runs = {m: [] for m in params}
        lk, trip, trip_cv = [], [], []
        for _ in range(max(1, repeat)):
            lk += baseline_lk(frames, max_tracks)
            ours, opencv = round_trip_lk(frames, params[DENSE])
            trip += ours
            trip_cv += opencv
            for m, p in params.items():
                runs[m].append(run_model(rig, frames, p, seed))
    finally:
        cv2.setNumThreads(prev_cv)
        numba.set_num_threads(prev_nb)
    lk_ms = float(np.median(lk))
    report = {"scenario": scenario, "seed": seed, "frames": len(frames), "size": list(rig.image_size),
              "max_tracks": max_tracks, "threads": threads, "repeat": repeat, "baseline_lk_ms": lk_ms,
              "lk_round_trip_ms": float(np.median(trip)), "opencv_round_trip_ms": float(np.median(trip_cv)),
              "target_ms": TARGET_MS, "models": {}}
    for m, rs in runs.items():
        track = np.concatenate([r["track_ms"] for r in rs])
        cls = np.concatenate([r["classify_ms"] for r in rs])
        motion = track + cls
        row = {"track_ms": float(np.median(track)), "classify_ms": float(np.median(cls)),
               "motion_ms": float(np.median(motion)), "motion_p90_ms": float(np.percentile(motion, 90)),
               "tracks_median": int(np.median(np.concatenate([r["tracks"] for r in rs]))),
               "motion_vs_baseline_lk": float(np.median(motion) / lk_ms), "scores": rs[0]["scores"]}
        if rs[0]["objects_ms"] is not None:
            obj = np.concatenate([r["objects_ms"] for r in rs])
            row["objects_ms"] = float(np.median(obj))
            row["total_ms"] = float(np.median(motion + obj))
        else:
            row["total_ms"] = row["motion_ms"]
        row["meets_target"] = bool(row["total_ms"] <= TARGET_MS)
        report["models"][m] = row
    return report


def format_table(report: dict) -> str:
    lines = [f"motion stage on sim '{report['scenario']}' seed {report['seed']}: {report['frames']} frames "
             f"{report['size'][0]}x{report['size'][1]}, max {report['max_tracks']} tracks "
             f"(corners {BENCH_CORNER_SPACING_PX:g} px apart), "
             f"{report['threads']} thread(s), medians over {report['repeat']} repeats",
             f"baseline: OpenCV LK forward only, defaults: {report['baseline_lk_ms']:.2f} ms/frame",
             f"the stage's own LK alone (forward + backward, its window, levels and criteria, "
             f"{report['max_tracks']} corners, one pyramid per frame): {report['lk_round_trip_ms']:.2f} ms/frame, "
             f"{report['lk_round_trip_ms'] / report['target_ms']:.0%} of the target; OpenCV's calcOpticalFlowPyrLK "
             f"for the same: {report['opencv_round_trip_ms']:.2f} ms/frame (stage / OpenCV "
             f"{report['lk_round_trip_ms'] / report['opencv_round_trip_ms']:.2f})",
             f"{'model':16s} {'tracks':>6s} {'track':>7s} {'classify':>8s} {'motion':>7s} {'objects':>7s} "
             f"{'total':>7s} {'x LK':>5s} {'target':>6s}  point P / R"]
    for m, r in report["models"].items():
        obj = f"{r['objects_ms']:7.2f}" if "objects_ms" in r else "      -"
        s = r["scores"]
        lines.append(f"{m:16s} {r['tracks_median']:6d} {r['track_ms']:7.2f} {r['classify_ms']:8.2f} "
                     f"{r['motion_ms']:7.2f} {obj} {r['total_ms']:7.2f} {r['motion_vs_baseline_lk']:5.1f} "
                     f"{'ok' if r['meets_target'] else 'over':>6s}  {s['precision']:.3f} / {s['recall']:.3f}")
    lines.append(f"(ms per frame; target total <= {report['target_ms']:.1f} ms on one core; {DENSE}: corners of "
                 f"quality {DENSE_CORNER_QUALITY:g}, {DENSE_CORNER_SPACING_PX:g} px apart, topped up below "
                 f"{DENSE_REPLENISH_BELOW:.0%} of the tracks, to carry {report['max_tracks']})")
    return "\n".join(lines)


def register(bsub) -> None:
    p = bsub.add_parser("motion", help="motion stage (KLT + MLESAC, both models) ms/frame at 320x240, 500 tracks")
    p.add_argument("--size", default="320x240", metavar="WxH",
                   help="frame size, px (the cost target is for 320x240; the OAK-D's native size is 640x400)")
    p.add_argument("--scenario", default="car_approach", help="sim scenario to time on")
    p.add_argument("--seed", type=int, default=1, help="sim seed")
    p.add_argument("--seconds", type=float, default=3.0, help="clip length, s")
    p.add_argument("--repeat", type=int, default=3, help="passes over the clip per model (median)")
    p.add_argument("--tracks", type=int, default=500, help="max tracks")
    p.add_argument("--threads", type=int, default=1, help="OpenCV / numba threads (1 = one core)")
    p.add_argument("--out", default=None, help="also write bench_motion.json into this folder")
    p.add_argument("--json", action="store_true", help="print the JSON report instead of the table")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from casnav.commands.evaluate import parse_size
    from casnav.commands.progress import ProgressBar

    size = parse_size(args.size)
    bar = ProgressBar("rendering frames")
    try:
        report = run_bench(args.scenario, args.seed, args.seconds, args.repeat, args.tracks, args.threads, bar, size)
    finally:
        bar.close()
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bench_motion.json").write_text(json.dumps(report, indent=1))
    print(json.dumps(report, indent=1) if args.json else format_table(report))
    return 0
