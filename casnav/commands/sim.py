"""``casnav sim SCENARIO OUT``: render a synthetic street scenario into a clip with ground truth."""

from __future__ import annotations

import sys
import time

from casnav.errors import CasnavError


def register(sub) -> None:
    p = sub.add_parser("sim", help="render a synthetic street scenario (stereo clip with ground truth)",
                       description="Render a synthetic street seen by a walking wearer's head-mounted "
                                   "stereo camera into a clip folder (clip spec v1) with gt/disparity, "
                                   "gt/moving, gt/objects.jsonl and gt/poses.csv.")
    p.add_argument("scenario", nargs="?", help="scenario name (see --list)")
    p.add_argument("out", nargs="?", help="output clip folder (must be empty or absent unless --overwrite)")
    p.add_argument("--list", action="store_true", help="list the scenarios and exit")
    p.add_argument("--renderer", choices=("street", "planar"), default="street",
                   help="the street simulator (default) or the planar renderer: photo-textured "
                        "scenes the method was not tuned on (casnav.sim.planar)")
    p.add_argument("--seed", type=int, default=0, help="scene seed (layout, textures, motion, noise)")
    p.add_argument("--width", type=int, default=320, help="image width, px")
    p.add_argument("--height", type=int, default=240, help="image height, px")
    p.add_argument("--fps", type=float, default=15.0, help="frame rate, Hz")
    p.add_argument("--seconds", type=float, default=4.0, help="clip duration, s")
    p.add_argument("--overwrite", action="store_true", help="replace an existing clip in OUT")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run, kernels=True)


def run(args) -> int:
    from casnav.sim.scenarios import DESCRIPTIONS, SCENARIOS
    planar = args.renderer == "planar"
    if args.list:
        if planar:
            from casnav.sim.planar import PLANAR_SCENARIOS
            print("\n".join(PLANAR_SCENARIOS))
            return 0
        for name in SCENARIOS:
            print(f"{name:16s} {DESCRIPTIONS[name]}")
        return 0
    if not args.scenario or not args.out:
        raise CasnavError("sim: give SCENARIO and OUT (e.g. `casnav sim car_approach /tmp/car`), "
                          "or --list to see the scenarios")
    from casnav.commands.progress import ProgressBar
    if planar:
        from casnav.sim.planar import write_planar as write_scenario
    else:
        from casnav.sim.render import write_scenario
    bar = ProgressBar(f"sim {args.scenario}", enabled=not args.quiet)
    t0 = time.perf_counter()
    try:
        out = write_scenario(args.scenario, args.out, seed=args.seed, width=args.width, height=args.height,
                             fps=args.fps, seconds=args.seconds, progress=bar, overwrite=args.overwrite)
    finally:
        bar.close()
    dt = time.perf_counter() - t0
    n = max(1, int(round(args.seconds * args.fps)))
    print(f"wrote {out} ({args.scenario}, seed {args.seed}, {args.width}x{args.height}, "
          f"{args.seconds:g} s at {args.fps:g} fps, {n} frames) in {dt:.1f} s "
          f"({1000 * dt / n:.0f} ms/frame incl. numba start-up and PNG writing)", file=sys.stderr)
    return 0
