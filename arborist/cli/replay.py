"""`arborist replay RUN`: play a recorded run back in the live meshcat scene."""

from __future__ import annotations

import argparse
import sys

from arborist.cli.argtypes import finite, positive, view_host_setting_problem


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `replay` subcommand."""
    parser = subparsers.add_parser(
        "replay",
        help="play a recorded run back in the live view",
        description=(
            "Play a recorded run (its recording <run>.mcap beside the report <run>.json: arm, "
            "tree, world and objects) back in the meshcat scene. RUN is the report path, the "
            ".mcap file or the stem, e.g. runs/sort-sim-0. Runs of the older format (<run>."
            "telemetry.csv and <run>.tree.jsonl) still play. A recording with nothing to play "
            "is an error (exit 2)."
        ),
    )
    parser.add_argument("run", metavar="RUN", nargs="?", help="report path or stem of the run")
    parser.add_argument("--telemetry", metavar="CSV", help="older format: a telemetry CSV file")
    parser.add_argument("--tree", metavar="JSONL", help="older format: a tree log file")
    parser.add_argument("--speed", type=positive, default=1.0, help="x real time (default 1)")
    parser.add_argument("--from", dest="start_s", type=finite, help="start at robot time S (s)")
    parser.add_argument("--to", dest="end_s", type=finite, help="stop at robot time S (s)")
    parser.add_argument("--loop", action="store_true", help="play again and again (Ctrl-C ends)")
    parser.add_argument(
        "--no-wait", action="store_true", help="start at once instead of waiting for a browser"
    )
    parser.add_argument(
        "--hold", action="store_true", help="keep the scene served after the end until Ctrl-C"
    )
    parser.add_argument("--robot", help="robot description (built-in name or path)")
    parser.add_argument(
        "--world", metavar="FILE", help="draw this world's table, objects, bins (older format)"
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Load the recording, open the view, play it; exit 0, or 2 on a bad recording or option."""
    import time

    from arborist.robot import RobotDescriptionError, load_robot
    from arborist.view import LiveView, ReplayError, ViewError, load_recording, play

    if args.run is None and args.telemetry is None and args.tree is None:
        print("arborist replay: give RUN, or --telemetry and/or --tree", file=sys.stderr)
        return 2
    try:
        recording = load_recording(args.run, telemetry=args.telemetry, tree=args.tree)
        description = load_robot(args.robot) if args.robot else None
        world = _load_world(args.world) if args.world else None
    except (ReplayError, RobotDescriptionError, ValueError) as error:
        print(f"arborist replay: {error}", file=sys.stderr)
        return 2
    problem = view_host_setting_problem()
    if problem:
        print(f"arborist replay: {problem}", file=sys.stderr)
        return 2
    if recording.empty:
        where = args.run or args.telemetry or args.tree
        print(f"arborist replay: {where}: the recording holds nothing to play", file=sys.stderr)
        return 2
    try:
        view = LiveView(description)
        url = view.start()
    except ViewError as error:
        print(f"arborist replay: {error}", file=sys.stderr)
        return 3
    try:
        print(f"live view: {url}", flush=True)
        if world is not None:
            view.publish_world(world)
        if not args.no_wait:
            print("waiting for a browser to open the view...", flush=True)
            view.wait_for_browser()
        while True:
            stats = play(recording, view, speed=args.speed, start_s=args.start_s, end_s=args.end_s)
            print(
                f"replayed {stats.recorded_s:.2f} s of robot time in {stats.wall_s:.2f} s "
                f"({stats.frames} frames)",
                flush=True,
            )
            if not args.loop:
                break
        view.flush()
        if view.error:
            print(f"arborist replay: {view.error}", file=sys.stderr)
            return 3
        if args.hold:
            print("holding the scene; Ctrl-C ends", flush=True)
            while True:
                time.sleep(3600)
    except ValueError as error:
        print(f"arborist replay: {error}", file=sys.stderr)
        return 2
    finally:
        view.close()
    return 0


def _load_world(path: str):
    from arborist.world import load_world

    return load_world(path)
