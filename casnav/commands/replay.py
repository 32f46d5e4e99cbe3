"""``casnav replay CLIP --out DIR``: the whole pipeline on a recorded or synthetic clip."""

from __future__ import annotations

import json
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("replay", help="run the pipeline on a clip: detections, masks, annotated video, sound")
    p.add_argument("clip", help="clip folder (casnav clip, KITTI raw drive or KITTI scene flow)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--config", help="TOML configuration (see `casnav config show`)")
    p.add_argument("--max-frames", type=int, help="process only the first N frames")
    p.add_argument("--no-video", action="store_true", help="do not write annotated.mp4")
    p.add_argument("--no-sound", action="store_true", help="do not write sound.wav")
    p.add_argument("--seed", type=int, default=0, help="seed of the random choices (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run, kernels=True)


def run(args) -> int:
    from casnav.commands.progress import ProgressBar
    from casnav.config import load_config
    from casnav.pipeline.replay import replay_clip

    config = load_config(args.config)
    bar = ProgressBar("replay", enabled=not args.quiet)
    try:
        out = replay_clip(args.clip, args.out, config, progress=bar, video=not args.no_video,
                          sound=not args.no_sound, max_frames=args.max_frames, seed=args.seed)
    finally:
        bar.close()
    print_summary(Path(out))
    return 0


def print_summary(out: Path) -> None:
    s = json.loads((out / "summary.json").read_text())
    print(f"{s['frames']} frames in {s['wall_s']:.1f} s ({s['fps_processed']} fps), "
          f"{s['frames_with_objects']} with moving objects")
    if s.get("skipped"):
        print(f"  {s['skipped']} of {s['frames_read']} frames skipped: the clip is faster than the analysis rate "
              f"(analysed at {s['analysis_fps']} fps; [motion] analysis_fps)")
    if s.get("right_offset_ms"):
        o = s["right_offset_ms"]
        print(f"  unsynchronised cameras: the right image came up to {o['max']:.1f} ms after the left (median "
              f"{o['median']:.1f} ms); depth was corrected for the head's motion, detection still suffers "
              "(a synchronised camera is better: see the README)")
    for t_s, event in s.get("view_events", []):
        print(f"  {t_s:7.2f} s: {event.replace('_', ' ')}"
              + (" (the camera sees nothing: covered lens, darkness, glare?)" if event == "view_blocked" else ""))
    for stage, v in s["stage_ms"].items():
        print(f"  {stage:>8}: median {v['median']:7.2f} ms   p95 {v['p95']:7.2f} ms")
    print(f"outputs in {out}/: " + ", ".join(sorted(p.name for p in out.iterdir())))
