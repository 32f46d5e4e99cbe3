"""``casnav clip info|validate|convert``: inspect, check and convert stereo clips."""

from __future__ import annotations

import sys

from casnav.io.clip import open_clip
from casnav.io.convert import convert_clip
from casnav.io.repair import repair_clip
from casnav.io.validate import errors, validate_clip


def _open_kwargs(args) -> dict:
    kw = {}
    if getattr(args, "scene", None) is not None:
        kw["scene"] = args.scene
    if getattr(args, "calib", None):
        kw["calib_path"] = args.calib
    return kw


def format_info(info: dict) -> str:
    """The lines ``casnav clip info`` prints for ``ClipBase.info()``."""
    return "\n".join([
        f"path:       {info['path']} ({info['kind']})",
        f"frames:     {info['frames']}",
        f"fps:        {info['fps']:.3f}",
        f"size:       {info['width']}x{info['height']} px",
        f"duration:   {info['duration_s']:.3f} s",
        f"rectified:  {'on read (raw images + calibration)' if info['rectified_on_read'] else 'yes (as stored)'}",
        f"f, cx, cy:  {info['f_px']:.3f}, {info['cx']:.3f}, {info['cy']:.3f} px",
        f"baseline:   {info['baseline_m']:.5f} m",
        f"has gt:     {'yes' if info['has_gt'] else 'no'}",
        "pair:       " + ("synchronised" if not info.get("right_offset_ms") else
                          f"unsynchronised: the right image {info['right_offset_ms']['median']:.1f} ms (median), "
                          f"up to {info['right_offset_ms']['max']:.1f} ms from the left"),
        f"source:     {info['source']}",
    ])


def cmd_info(args) -> int:
    print(format_info(open_clip(args.path, **_open_kwargs(args)).info()))
    return 0


def cmd_validate(args) -> int:
    problems = validate_clip(args.path, decode=not args.quick)
    for p in problems:
        print(p)
    bad = errors(problems)
    if bad:
        print(f"{args.path}: {len(bad)} problem(s)", file=sys.stderr)
        return 1
    print("OK")
    return 0


def cmd_convert(args) -> int:
    from casnav.commands.progress import ProgressBar

    bar = ProgressBar("convert", enabled=not args.quiet)
    try:
        res = convert_clip(args.src, args.out, overwrite=args.overwrite, max_frames=args.max_frames,
                           progress=bar, **_open_kwargs(args))
    finally:
        bar.close()
    for note in res.notes:
        print(f"note: {note}", file=sys.stderr)
    print(f"wrote {res.frames} frames to {args.out}")
    return 0


def cmd_repair(args) -> int:
    res = repair_clip(args.path)
    if not res.changed:
        print(f"{args.path}: closed clip, nothing to repair ({res.frames} frames)")
        return 0
    kept = "; the interrupted last frame was complete and is kept" if res.recovered else ""
    print(f"{args.path}: {res.frames} frames, {len(res.removed)} partial file(s) removed{kept}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("clip", help="inspect, validate and convert stereo clips (casnav, KITTI)")
    csub = p.add_subparsers(dest="clip_command", metavar="ACTION")

    def dataset_opts(q):
        q.add_argument("--scene", type=int, default=None, help="KITTI scene flow: scene number (default: first)")
        q.add_argument("--calib", default=None, help="KITTI: calib_cam_to_cam.txt to use")

    q = csub.add_parser("info", help="frames, fps, size, duration, geometry, gt, source")
    q.add_argument("path", help="casnav clip, KITTI raw drive or KITTI scene flow folder")
    dataset_opts(q)
    q.set_defaults(func=cmd_info)

    q = csub.add_parser("validate", help="check a casnav clip against the format spec (exit 0 = OK)")
    q.add_argument("path")
    q.add_argument("--quick", action="store_true", help="read PNG headers only (do not decode)")
    q.set_defaults(func=cmd_validate)

    q = csub.add_parser("repair", help="close a clip whose recorder was killed (keeps every complete frame)")
    q.add_argument("path")
    q.set_defaults(func=cmd_repair)

    q = csub.add_parser("convert", help="write any readable clip (e.g. KITTI) as a casnav clip")
    q.add_argument("src")
    q.add_argument("out")
    q.add_argument("--overwrite", action="store_true", help="replace the clip files in OUT")
    q.add_argument("--max-frames", type=int, default=None)
    q.add_argument("--quiet", action="store_true", help="no progress on stderr")
    dataset_opts(q)
    q.set_defaults(func=cmd_convert)

    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])
