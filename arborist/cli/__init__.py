"""The `arborist` command: one subcommand module per concern.

Each module named in COMMAND_MODULES defines `register(subparsers)`, which adds its subcommands
and sets `handler=` on each; a handler takes the parsed arguments and returns the exit status.
Modules import heavy dependencies (OpenCV, py_trees, the simulator) inside their handlers, so that
`arborist --help` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from arborist import __version__

COMMAND_MODULES: tuple[str, ...] = ("calibrate", "mission", "device", "replay", "recording", "tune")

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="arborist",
        description="Behaviour-tree missions for a robot-arm work cell (RBE 3001 arm).",
    )
    parser.add_argument("--version", action="version", version=f"arborist {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(f"arborist.cli.{name}").register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `arborist` command; returns the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except KeyboardInterrupt:
        print("arborist: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
