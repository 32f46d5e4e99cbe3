"""``casnav depth`` (disparity of one pair) and ``casnav eval-depth`` (score it against GT)."""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace

import numpy as np

from casnav.errors import CasnavError


def register(sub) -> None:
    p = sub.add_parser("depth", help="dense disparity of a rectified pair (KITTI uint16 PNG)")
    p.add_argument("left", help="left rectified image")
    p.add_argument("right", help="right rectified image")
    p.add_argument("--out", required=True, help="disparity PNG to write (uint16, px*256, 0 = invalid)")
    _method_args(p)
    p.add_argument("--repeat", type=int, default=1, help="run K times after one warm-up (timing)")
    p.add_argument("--json", action="store_true", help="print median ms per call and map stats as JSON")
    p.set_defaults(func=run_depth, kernels=True)

    e = sub.add_parser("eval-depth", help="score a depth method against ground-truth disparity")
    e.add_argument("left", nargs="?", help="left rectified image")
    e.add_argument("right", nargs="?", help="right rectified image")
    e.add_argument("gt", nargs="?", help="GT disparity: KITTI uint16 PNG, 8-bit PNG (px) or .npz")
    e.add_argument("--gt-scale", type=float,
                   help="divide the GT values by this (e.g. 4 for Middlebury 2003 quarter size)")
    e.add_argument("--nonocc", help="non-occlusion mask PNG (non-zero = visible in both)")
    e.add_argument("--pair", help="a bundled pair instead of files: motorcycle, aloe or cones")
    e.add_argument("--width", type=int, help="resize the pair (and GT) to this width first")
    _method_args(e)
    e.add_argument("--json", action="store_true", help="print the scores as JSON")
    e.set_defaults(func=run_eval, kernels=True)


def _method_args(p) -> None:
    p.add_argument("--method", choices=("bt-dp", "sgbm"), default="bt-dp", help="default bt-dp")
    p.add_argument("--ndisp", type=int, help="disparities searched (default from DepthParams)")
    p.add_argument("--threads", type=int, help="threads (default 1)")
    p.add_argument("--no-fill", action="store_true", help="leave invalid pixels invalid (not dense)")


def params_from_args(args):
    from casnav.stereo.params import DepthParams

    p = replace(DepthParams(), method=args.method)
    if args.ndisp is not None:
        if args.ndisp < 2:
            raise CasnavError(f"--ndisp must be >= 2, got {args.ndisp}")
        p = replace(p, ndisp=args.ndisp)
    if args.threads is not None:
        p = replace(p, threads=max(1, args.threads))
    if args.no_fill:
        p = replace(p, fill=False)
    return p


def _read_pair(left_path, right_path):
    from casnav.io.png import read_image

    left, right = read_image(left_path), read_image(right_path)
    if left.shape[:2] != right.shape[:2]:
        raise CasnavError(f"{left_path} is {left.shape[1]}x{left.shape[0]} but {right_path} is "
                          f"{right.shape[1]}x{right.shape[0]}: give a rectified pair of one size")
    for path, img in ((left_path, left), (right_path, right)):
        if img.dtype != np.uint8:
            raise CasnavError(f"{path}: expected an 8-bit image, got {img.dtype}")
    return left, right


def timed_disparity(left, right, params, repeat: int = 1):
    """Disparity with timing: one warm-up call, then ``repeat`` timed calls.
    Returns (disparity_px, confidence, times_ms list)."""
    from casnav.stereo.disparity import BTDPMatcher, compute_disparity

    matcher = BTDPMatcher(params) if params.method == "bt-dp" else None
    try:
        disp, conf = compute_disparity(left, right, params, matcher=matcher)
        times = []
        for _ in range(max(1, repeat)):
            t0 = time.perf_counter()
            disp, conf = compute_disparity(left, right, params, matcher=matcher)
            times.append((time.perf_counter() - t0) * 1e3)
    finally:
        if matcher is not None:
            matcher.close()
    return disp, conf, times


def run_depth(args) -> int:
    from casnav.stereo.disparity_png import write_kitti_disparity

    params = params_from_args(args)
    left, right = _read_pair(args.left, args.right)
    try:
        disp, conf, times = timed_disparity(left, right, params, args.repeat)
    except ValueError as e:
        raise CasnavError(f"{args.left}: {e}") from None
    write_kitti_disparity(args.out, disp)
    valid = np.isfinite(disp)
    summary = {"method": params.method, "ndisp": params.ndisp, "threads": params.threads,
               "width": int(left.shape[1]), "height": int(left.shape[0]), "repeat": len(times),
               "median_ms": round(float(np.median(times)), 3), "density_pct": round(100.0 * valid.mean(), 2),
               "out": str(args.out)}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{args.out}: {summary['width']}x{summary['height']} {params.method}, "
              f"{summary['density_pct']}% valid, median {summary['median_ms']} ms over {len(times)} call(s)")
    return 0


def evaluate_pair(left, right, gt_px, params, nonocc=None) -> dict:
    """Library call behind ``eval-depth``: disparity of the pair scored against ``gt_px``."""
    from casnav.evaluate.depth_metrics import disparity_metrics

    disp, _, times = timed_disparity(left, right, params, 1)
    scores = disparity_metrics(disp, gt_px, nonocc)
    scores["ms"] = round(float(np.median(times)), 3)
    return scores


def run_eval(args) -> int:
    from casnav.stereo.pairs import GTPair, named_pair, scale_pair
    from casnav.stereo.disparity_png import read_disparity

    params = params_from_args(args)
    if args.pair:
        pair = named_pair(args.pair)
    else:
        if not (args.left and args.right and args.gt):
            raise CasnavError("eval-depth needs LEFT RIGHT GT files, or --pair NAME")
        left, right = _read_pair(args.left, args.right)
        gt = read_disparity(args.gt, args.gt_scale)
        if gt.shape != left.shape[:2]:
            raise CasnavError(f"{args.gt} is {gt.shape[1]}x{gt.shape[0]} but the images are "
                              f"{left.shape[1]}x{left.shape[0]}")
        nonocc = None
        if args.nonocc:
            from casnav.io.png import read_image
            m = read_image(args.nonocc)
            nonocc = (m if m.ndim == 2 else m[..., 0]) > 0
        from casnav.stereo.disparity import to_gray
        pair = GTPair("files", to_gray(left), to_gray(right), gt, nonocc)
    if args.width:
        pair = scale_pair(pair, args.width)
    if args.ndisp is None:
        from casnav.stereo.pairs import ndisp_for
        params = replace(params, ndisp=ndisp_for(pair))
    scores = evaluate_pair(pair.left, pair.right, pair.gt_px, params, pair.nonocc)
    scores.update(pair=pair.name, method=params.method, ndisp=params.ndisp)
    if args.json:
        print(json.dumps(scores))
        return 0
    print(f"{pair.name} {pair.left.shape[1]}x{pair.left.shape[0]} {params.method} ndisp {params.ndisp}: "
          f"{scores['ms']} ms")
    for region in ("all", "nonocc"):
        r = scores[region]
        print(f"  {region:>6}: bad-1 {r['bad1']:6.2f}%  bad-2 {r['bad2']:6.2f}%  bad-4 {r['bad4']:6.2f}%  "
              f"MAE {r['mae_px']:.3f} px  density {r['density']:.1f}%", file=sys.stdout)
    return 0
