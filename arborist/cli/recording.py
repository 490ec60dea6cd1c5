"""`arborist export RUN --csv DIR` and `arborist plot RUN [--output FILE.png]`: a recorded run
as spreadsheets and as a picture. Exit 0, or 2 for a run that cannot be read or holds nothing."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from arborist.exitcodes import EXIT_USAGE


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `export` and `plot`."""
    export = subparsers.add_parser(
        "export",
        help="write a recorded run as CSV files",
        description=(
            "Write a recorded run (<run>.mcap) as CSV files in DIR: telemetry.csv (the columns "
            "of the drivers' telemetry CSV), tree_events.csv and object_events.csv. RUN is the "
            "report path, the .mcap file or the stem, e.g. runs/sort-sim-0."
        ),
    )
    export.add_argument("run", metavar="RUN", help="report path, .mcap file or stem of the run")
    export.add_argument("--csv", metavar="DIR", type=Path, required=True, help="output folder")
    export.set_defaults(handler=_export)
    plot = subparsers.add_parser(
        "plot",
        help="draw a recorded run: joints, torques, gripper, tree timeline, object cycles",
        description=(
            "Draw a recorded run into a PNG: joint angles against setpoints, velocities, "
            "load-cell torques, gripper opening, the tree's timeline (one row per node, "
            "coloured by status, with the object handled) and each object's cycle."
        ),
    )
    plot.add_argument("run", metavar="RUN", help="report path, .mcap file or stem of the run")
    plot.add_argument(
        "--output", metavar="FILE.png", type=Path, help="image file (default: <run>.png)"
    )
    plot.set_defaults(handler=_plot)


def _load(command: str, run: str):
    from arborist.recording.reader import RecordingError, load_run

    try:
        log = load_run(run)
    except RecordingError as error:
        print(f"arborist {command}: {error}", file=sys.stderr)
        return None
    if log.empty:
        print(f"arborist {command}: {log.path}: the recording holds nothing", file=sys.stderr)
        return None
    if not log.complete:
        print(f"arborist {command}: warning: {log.path}: {log.damage}", file=sys.stderr)
    return log


def _export(args: argparse.Namespace) -> int:
    from arborist.recording.export import export_csv

    if args.csv.exists() and not args.csv.is_dir():
        print(f"arborist export: --csv {args.csv}: is a file; give a folder", file=sys.stderr)
        return EXIT_USAGE
    log = _load("export", args.run)
    if log is None:
        return EXIT_USAGE
    try:
        for path in export_csv(log, args.csv):
            print(f"wrote {path}")
    except OSError as error:
        print(f"arborist export: {args.csv}: {error.strerror or error}", file=sys.stderr)
        return EXIT_USAGE
    return 0


def _plot(args: argparse.Namespace) -> int:
    from arborist.recording.plot import plot_run

    log = _load("plot", args.run)
    if log is None:
        return EXIT_USAGE
    output = args.output or log.path.with_suffix(".png")
    try:
        result = plot_run(log, output)
    except OSError as error:
        print(f"arborist plot: {output}: {error.strerror or error}", file=sys.stderr)
        return EXIT_USAGE
    print(f"wrote {result.path} ({result.width_px}x{result.height_px})")
    return 0
