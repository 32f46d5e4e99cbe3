"""``casnav eval CLIP… [--detections DIR…] [--json] [--out DIR]``: score detections against GT;
``casnav eval --sim-seeds S… [--size WxH] [--config F]``: the same over every sim scenario of each
seed (rendered once into OUT/clips/ and reused)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from casnav.errors import CasnavError


def register(sub) -> None:
    p = sub.add_parser("eval", aliases=["evaluate"],
                       help="score detections against ground truth: object, warning and pixel metrics")
    p.add_argument("clips", nargs="*", metavar="CLIP", help="clip folders with ground truth")
    p.add_argument("--sim-seeds", nargs="+", type=int, metavar="S",
                   help="also every sim scenario for each of these seeds (rendered into OUT/clips/ on "
                        "first use; e.g. 201 202)")
    p.add_argument("--size", default="320x240", metavar="WxH",
                   help="image size of the --sim-seeds clips (default 320x240; the OAK-D's own: 640x400)")
    p.add_argument("--renderer", choices=("street", "planar"), default="street",
                   help="renderer of the --sim-seeds clips: the street simulator (default) or the planar one, "
                        "photo-textured scenes the method was not tuned on")
    p.add_argument("--seconds", type=float, default=4.0, help="length of the --sim-seeds clips, s (default 4)")
    p.add_argument("--fps", type=float, default=15.0,
                   help="frame rate of the --sim-seeds clips, frames/s (default 15; the OAK-D runs at 30)")
    p.add_argument("--config", help="TOML configuration of the replay (e.g. [motion] model = \"homography\")")
    p.add_argument("--detections", nargs="+", metavar="DIR",
                   help="replay output folders (detections.jsonl, masks/), one per clip, in order; "
                        "without it the pipeline is run on each clip first (into --out/CLIPNAME)")
    p.add_argument("--out", metavar="DIR", help="write eval.json and a plot per clip here "
                                                "(default: eval/ in the working folder)")
    p.add_argument("--json", action="store_true", help="print the JSON instead of the table")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run, kernels=True)


def parse_size(text: str) -> tuple[int, int]:
    """(width, height) px from "WxH"."""
    try:
        w, h = (int(v) for v in str(text).lower().split("x"))
    except ValueError:
        raise CasnavError(f"--size must be WIDTHxHEIGHT in px, e.g. 640x400 (got {text!r})") from None
    if w < 16 or h < 16:
        raise CasnavError(f"--size {text}: the sim renders at least 16x16 px")
    return w, h


def evaluate_clips(clips, detections=None, out_dir="eval", progress_factory=None, config=None) -> dict:
    """Library call behind the command: replay when needed (with ``config``, None = defaults),
    score, write eval.json and plots. Returns the summary dict
    (``casnav.evaluate.report.summarize``) plus "plots" and "json" paths."""
    from casnav.evaluate.report import evaluate_clip, summarize
    from casnav.viz.eval_plots import plot_clip

    out = Path(out_dir)
    if detections is not None and len(detections) != len(clips):
        raise CasnavError(f"--detections gives {len(detections)} folders for {len(clips)} clips; "
                          "give one per clip, in the same order")
    names = [Path(c).resolve().name for c in clips]
    if len(set(names)) != len(names):
        raise CasnavError("two clips have the same folder name; evaluate them separately")
    scores = []
    for k, clip in enumerate(clips):
        if detections is None:
            from casnav.pipeline.replay import replay_clip  # late: runs the whole pipeline

            bar = progress_factory(f"replay {names[k]}") if progress_factory else None
            try:
                det = replay_clip(clip, out / names[k], config, bar)
            finally:
                if bar is not None:
                    bar.close()
        else:
            det = detections[k]
        bar = progress_factory(f"eval {names[k]}") if progress_factory else None
        try:
            scores.append(evaluate_clip(clip, det, progress=bar))
        finally:
            if bar is not None:
                bar.close()
    summary = summarize(scores)
    out.mkdir(parents=True, exist_ok=True)
    plots = [str(plot_clip(s, out / f"{names[k]}_eval.png")) for k, s in enumerate(scores)]
    summary["plots"] = plots
    json_path = out / "eval.json"
    json_path.write_text(json.dumps(summary, indent=2) + "\n")
    summary["json"] = str(json_path)
    return summary


def run(args) -> int:
    from casnav.commands.progress import ProgressBar
    from casnav.evaluate.report import scores_text

    factory = None if args.quiet else (lambda label: ProgressBar(label))
    out = args.out or "eval"
    clips = list(args.clips)
    if args.sim_seeds:
        if args.detections:
            raise CasnavError("--sim-seeds replays the sim clips itself; it does not take --detections")
        from casnav.sim.suite import suite_clips

        clips += [str(c) for c in suite_clips(args.sim_seeds, Path(out) / "clips", parse_size(args.size),
                                              fps=args.fps, seconds=args.seconds,
                                              progress_factory=factory, renderer=args.renderer)]
    if not clips:
        raise CasnavError("eval: give CLIP folders, or --sim-seeds to score the sim scenarios")
    config = None
    if args.config:
        from casnav.config import load_config

        config = load_config(args.config)
    summary = evaluate_clips(clips, args.detections, out, factory, config)
    if args.json:
        print(json.dumps({k: v for k, v in summary.items() if k not in ("plots", "json")}, indent=2))
    else:
        print(scores_text(summary))
        print(f"JSON: {summary['json']}   plots: {', '.join(summary['plots'])}", file=sys.stderr)
    return 0
