"""The ``casnav`` command line: a thin layer over the library.

Each subcommand lives in a module of ``casnav.commands`` that defines ``register(subparsers)``;
the registered handler takes the parsed arguments and returns an exit code. This is the one place
where exceptions become user-facing messages. A command that runs numba kernels sets
``kernels=True`` in its defaults: it then says when numba compiles (``progress.CompileNotice``).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from casnav import __version__
from casnav.errors import CasnavError

# Order is the order of `casnav --help`: the pipeline, then the tools.
COMMAND_MODULES = (
    "casnav.commands.run",
    "casnav.commands.replay",
    "casnav.commands.demo",
    "casnav.commands.record",
    "casnav.commands.clip",
    "casnav.commands.sim",
    "casnav.commands.depth",
    "casnav.commands.evaluate",
    "casnav.commands.calibrate",
    "casnav.commands.audio",
    "casnav.commands.config",
    "casnav.commands.bench",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="casnav",
        description="Find what moves by itself in a head-mounted stereo stream and turn it into sound.")
    parser.add_argument("--version", action="version", version=f"casnav {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        if importlib.util.find_spec(name) is None:  # a command not built yet
            continue
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        if getattr(args, "kernels", False):  # (commands that run numba kernels set kernels=True)
            from casnav.commands.progress import CompileNotice

            with CompileNotice(enabled=not getattr(args, "quiet", False)):
                return int(args.func(args) or 0)
        return int(args.func(args) or 0)
    except CasnavError as e:
        print(f"casnav: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("casnav: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
