"""``casnav bench …``: benchmark commands. Each benchmark module in ``casnav.bench`` defines
``register(bench_subparsers)``. Benchmarks report medians and ratios against a baseline run in the
same process (the machines are shared and noisy)."""

from __future__ import annotations

import importlib

BENCH_MODULES = (
    "casnav.bench.depth",
    "casnav.bench.motion",
    "casnav.bench.sound",
    "casnav.bench.live",
)


def register(sub) -> None:
    p = sub.add_parser("bench", help="benchmarks: depth, motion, sound, live")
    bsub = p.add_subparsers(dest="bench", metavar="BENCH")
    for name in BENCH_MODULES:
        if importlib.util.find_spec(name) is None:  # a benchmark not built yet
            continue
        importlib.import_module(name).register(bsub)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1], kernels=True)  # (for every benchmark)
