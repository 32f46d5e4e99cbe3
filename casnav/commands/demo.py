"""``casnav demo``: the main job on the bundled default clip.

Renders the default clip on first use, replays it through the whole pipeline into ``out/demo``
(detections, masks, annotated video, sound), then scores the detections against the clip's
ground truth.
"""

from __future__ import annotations

from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the pipeline on the bundled default clip and score it")
    p.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    p.add_argument("--config", help="TOML configuration")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=run, kernels=True)


def run(args) -> int:
    from casnav.commands.progress import ProgressBar
    from casnav.commands.replay import print_summary
    from casnav.config import load_config
    from casnav.pipeline.replay import replay_clip
    from casnav.recordings import DEFAULT_CLIP, ensure_clip

    bar = ProgressBar(f"render {DEFAULT_CLIP.name} clip", enabled=not args.quiet)
    clip = ensure_clip(DEFAULT_CLIP, progress=bar)
    bar.close()
    print(f"clip: {clip} ({DEFAULT_CLIP.scenario}, seed {DEFAULT_CLIP.seed})")
    config = load_config(args.config)
    bar = ProgressBar("replay", enabled=not args.quiet)
    out = Path(args.out)
    replay_clip(clip, out, config, progress=bar)
    bar.close()
    print_summary(out)
    from casnav.commands.evaluate import evaluate_clips
    from casnav.evaluate.report import scores_text

    summary = evaluate_clips([clip], [out], out / "eval")
    print(scores_text(summary))
    print(f"scores: {summary['json']}   plot: {', '.join(summary['plots'])}")
    return 0
