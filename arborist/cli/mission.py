"""Mission commands: run, validate, tree, plugins, schema.

Exit codes: 0 success / valid, 1 mission failure or timeout, 2 invalid mission or usage,
3 device or runtime error, 4 the report could not be written (or its path is another live run's),
130 interrupted (SIGINT), 143 terminated (SIGTERM), 129 hung up (SIGHUP).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from arborist.cli.argtypes import listen_host, seed, view_host_setting_problem
from arborist.cli.outputs import check_writable
from arborist.exitcodes import EXIT_ERROR, EXIT_USAGE

NO_VIEW_ENV = "ARBORIST_NO_VIEW"
"""Set (not '' or '0'), `arborist run` opens no live view; the pytest plugin sets it."""


def view_wanted(flag: bool) -> bool:
    """Whether `arborist run` opens the live view: --no-view not given and ARBORIST_NO_VIEW
    unset, empty or '0'."""
    return flag and os.environ.get(NO_VIEW_ENV, "").strip() in ("", "0")


def _add_trust_options(parser: argparse.ArgumentParser) -> None:
    """--no-plugin-folders and --trust: which plugin code a mission may bring along."""
    parser.add_argument(
        "--no-plugin-folders",
        dest="plugin_folders",
        action="store_false",
        help="load only installed plugins (entry points), never a mission's plugins: folders "
        "(whose code runs as soon as the mission is validated): for missions you do not trust",
    )
    parser.add_argument(
        "--trust",
        metavar="FOLDER",
        action="append",
        type=Path,
        default=[],
        help="also allow plugin folders and include: files from FOLDER (default: only from the "
        "mission's own folder; repeatable; also ARBORIST_TRUST, os.pathsep-separated)",
    )


def _trust(args: argparse.Namespace):
    from arborist.mission.load import Trust

    return Trust.from_settings(getattr(args, "plugin_folders", True), getattr(args, "trust", []))


def device_kind(text: str) -> str:
    """An argparse type for --device: sim, mock, hid or hid:SERIAL (arborist.drivers.connect)."""
    from arborist.drivers import split_kind

    try:
        split_kind(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return text


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the mission subcommands."""
    run = subparsers.add_parser("run", help="validate and run a mission")
    run.add_argument("mission", type=Path, help="mission file (YAML)")
    run.add_argument(
        "--device", type=device_kind, help="sim | mock | hid | hid:SERIAL, overrides the mission's"
    )
    run.add_argument("--world", type=Path, help="world file, overrides the mission's world:")
    run.add_argument("--seed", type=seed, default=0, help="simulator / mock seed (default 0)")
    pace = run.add_mutually_exclusive_group()
    pace.add_argument(
        "--fast", dest="realtime", action="store_false", help="simulated time (default)"
    )
    pace.add_argument(
        "--realtime", dest="realtime", action="store_true", help="follow the wall clock"
    )
    run.add_argument(
        "--report",
        type=Path,
        help="run report path (default runs/<mission>-<device>-<seed>.json); recordings are "
        "written beside it",
    )
    run.add_argument(
        "--allow-uncalibrated",
        action="store_true",
        help="run on a real arm that is not calibrated (for a mission that homes it itself)",
    )
    run.add_argument(
        "--no-view",
        dest="view",
        action="store_false",
        help=f"no live meshcat view (also when {NO_VIEW_ENV} is set to anything but 0)",
    )
    hold = run.add_mutually_exclusive_group()
    hold.add_argument(
        "--hold",
        metavar="SECONDS",
        nargs="?",
        type=_seconds,
        const=math.inf,
        default=None,
        help="keep the live view up after the run ends, for SECONDS or (no value) until Ctrl-C "
        "(default: until Ctrl-C when stdin is a terminal; not at all when it is not, e.g. in "
        "scripts and CI)",
    )
    hold.add_argument(
        "--no-hold",
        dest="hold",
        action="store_const",
        const=0.0,
        help="end as soon as the run ends (the live view closes with it)",
    )
    run.add_argument(
        "--view-host",
        metavar="HOST",
        type=listen_host,
        help="address the live view's web server listens on (default 127.0.0.1, this machine "
        "only; 0.0.0.0 shows the cell to anyone who can reach this machine)",
    )
    _add_trust_options(run)
    # A campaign case on its own (docs/campaigns.md): what a campaign summary's commands use.
    case = run.add_argument_group("campaign case (arborist.campaign)")
    case.add_argument("--faults", type=Path, help="fault mix file; faults drawn from --seed")
    case.add_argument(
        "--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
        help="override a node parameter (repeatable)",
    )  # fmt: skip
    run.add_argument(
        "--foxglove",
        action="store_true",
        help="serve live plots (the recording's channels) over the Foxglove WebSocket protocol",
    )
    run.add_argument(
        "--foxglove-port",
        type=_port,
        default=8765,
        metavar="N",
        help="port of the live-plot server on 127.0.0.1 (default 8765; 0 picks a free one)",
    )
    run.set_defaults(handler=_run, realtime=False)

    validate = subparsers.add_parser(
        "validate", help="check a mission; list every error (runs its plugin folders' code)"
    )
    validate.add_argument("mission", type=Path, help="mission file (YAML)")
    _add_trust_options(validate)
    validate.set_defaults(handler=_validate)

    tree = subparsers.add_parser("tree", help="print a mission's tree (text, dot or PNG)")
    tree.add_argument("mission", type=Path, help="mission file (YAML)")
    _add_trust_options(tree)
    tree.add_argument("--format", choices=("text", "dot", "png"), default="text")
    tree.add_argument(
        "--output",
        type=Path,
        help="file for dot/png (png default: <mission>.png beside the mission file)",
    )
    tree.set_defaults(handler=_tree)

    plugins = subparsers.add_parser("plugins", help="list node types with parameters and ports")
    plugins.add_argument("--mission", type=Path, help="also load this mission's plugin folders")
    _add_trust_options(plugins)
    plugins.set_defaults(handler=_plugins)

    schema = subparsers.add_parser("schema", help="print the JSON Schema of mission files")
    schema.add_argument("--mission", type=Path, help="also load this mission's plugin folders")
    _add_trust_options(schema)
    schema.set_defaults(handler=_schema)


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0 s, got {text}")
    return value


def hold_seconds(hold: float | None, interactive: bool) -> float:
    """How long `arborist run` keeps its live view up after the run (s; inf: until Ctrl-C):
    --hold/--no-hold if given, else until Ctrl-C on a terminal and not at all otherwise."""
    if hold is not None:
        return hold
    return math.inf if interactive else 0.0


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a port number, got {text!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"a port is 0..65535, got {port}")
    return port


def _live_plots(port: int) -> list:
    """The Foxglove live-plot server as a run observer (its URL printed), or nothing."""
    from arborist.recording.live import LiveServer, LiveServerError

    try:
        server = LiveServer(port=port)
    except LiveServerError as error:
        print(f"arborist: no live plots: {error}", file=sys.stderr)
        return []
    print(f"live plots: {server.url} (in Foxglove: Open connection, Foxglove WebSocket)")
    return [server]


def _warn_problems(registry) -> None:
    for problem in registry.problems:
        print(f"arborist: warning: {problem}", file=sys.stderr)


def _print_issues(issues) -> None:
    for issue in issues:
        print(issue, file=sys.stderr)
    print(f"{len(issues)} error(s); the mission is invalid", file=sys.stderr)


def _load_valid(args: argparse.Namespace):
    from arborist.mission import default_registry, validate_mission

    registry = default_registry()
    _warn_problems(registry)
    mission, issues = validate_mission(args.mission, registry, trust=_trust(args))
    return mission, issues


def _validate(args: argparse.Namespace) -> int:
    mission, issues = _load_valid(args)
    if issues:
        _print_issues(issues)
        return EXIT_USAGE
    count = sum(1 for _ in _built(mission).iterate())
    print(f"{args.mission}: valid ({count} nodes, {len(mission.subtrees)} subtrees)")
    return 0


def _built(mission):
    """The mission's py_trees root as a run builds it (subtrees expanded): what `tree` shows and
    what a run's report counts, node by node."""
    from arborist.mission import Context, RunReport, build_tree

    context = Context(mission, mission.robot, RunReport(mission.name, mission.device, 0, float))
    return build_tree(mission, context)


def _run(args: argparse.Namespace) -> int:
    from arborist import signals

    # Imports and installed plugins load with signals held: an import cut short by an exception
    # breaks its C extension for good, and the report still has to be written afterwards.
    with signals.deferred():
        import arborist.view.recorder  # noqa: F401  (the recorder; names the recordings)
        from arborist.mission import default_registry
        from arborist.mission.run import report_interrupted
        from arborist.mission.terminal import TerminalView
        from arborist.view.session import ViewHold

        registry = default_registry()
    with ViewHold() as hold:
        try:
            signals.check()
            # here a signal still gets its report; --view-host was checked as it was parsed
            check_setting = not args.view_host and view_wanted(args.view)
            problem = view_host_setting_problem() if check_setting else None
            if problem:
                print(f"arborist run: {problem}", file=sys.stderr)
                return EXIT_USAGE
            _warn_problems(registry)
            result = _run_mission(args, registry, TerminalView())
        except BaseException as error:  # a signal before the run began: its report all the same
            if not signals.is_signal(error):
                raise
            with signals.deferred():
                result = report_interrupted(
                    args.mission,
                    signals.signal_of(error),
                    device=args.device,
                    seed=args.seed,
                    report_path=args.report,
                )
    code = _summarise(result)
    if signals.received() is None:  # an interrupted run ends at once
        _hold_view(hold, hold_seconds(args.hold, sys.stdin.isatty()))
    return code


def _hold_view(hold, seconds: float) -> None:
    """Keep the ended run's live view up for `seconds`; a signal (Ctrl-C, SIGTERM) ends it."""
    from arborist import signals

    try:
        hold.wait(seconds)
    except BaseException as error:
        hold.release()
        if not signals.is_signal(error):
            raise


def _run_mission(args: argparse.Namespace, registry, terminal):
    from arborist.mission import run_mission

    if args.view_host:
        from arborist.view.backend import VIEW_HOST_ENV

        os.environ[VIEW_HOST_ENV] = args.view_host  # the view's processes inherit it
        if args.view_host not in ("127.0.0.1", "localhost", "::1"):
            print(
                f"arborist: warning: the live view listens on {args.view_host}: anyone who can "
                "reach that address can watch the cell",
                file=sys.stderr,
            )
    plots = _live_plots(args.foxglove_port) if args.foxglove else []
    if args.faults or args.set:
        return _run_case(args, terminal)  # None: the case is invalid
    return run_mission(
        args.mission,
        device=args.device,
        world=args.world,
        seed=args.seed,
        realtime=args.realtime,
        report_path=args.report,
        observers=[terminal, *plots],
        view=view_wanted(args.view),
        record=True,
        registry=registry,
        trust=_trust(args),
        allow_uncalibrated=args.allow_uncalibrated,
    )


def _summarise(result) -> int:
    """Print how the run ended, where its files are, and return its exit status."""
    from arborist.view import run_files

    if result is None:  # an invalid campaign case (--faults/--set); the message is printed
        return EXIT_USAGE
    if result.report_path is None:  # refused before anything ran (the path is held)
        print(f"arborist: {result.write_error or result.reason}", file=sys.stderr)
        return result.exit_code
    if result.issues:
        _print_issues(result.issues)
    report = result.report
    if result.outcome == "error" and not report.extra.get("device_error", False):
        print(
            f"arborist: the error's traceback is in the report ({result.report_path}, 'traceback')",
            file=sys.stderr,
        )
    summary = (
        f"{result.outcome}: {result.reason}" if result.reason else result.outcome
    ) + f"  ({report.duration_s:.2f} s robot time, {report.ticks} ticks)"
    stream = sys.stdout if result.outcome == "success" else sys.stderr
    print(summary, file=stream)
    for problem in report.errors if not result.issues else []:
        if problem != result.reason:  # the summary says it already
            print(f"arborist: {problem}", file=sys.stderr)
    if result.write_error:
        print(f"arborist: the report was not written: {result.write_error}", file=sys.stderr)
        return result.exit_code
    print(f"report: {result.report_path}", file=stream)
    if not result.issues and run_files(result.report_path).recording.is_file():
        print(f"replay: arborist replay {result.report_path}", file=stream)
    return result.exit_code


def _run_case(args: argparse.Namespace, terminal):
    """`run --faults/--set`: one campaign case (arborist.campaign.single); None if invalid."""
    from arborist.campaign import CampaignError
    from arborist.campaign.single import run_one

    if args.realtime:
        print("arborist: --faults/--set run in simulated time; drop --realtime", file=sys.stderr)
        return None
    try:
        return run_one(
            args.mission, seed=args.seed, device=args.device, world=args.world,
            faults=args.faults, settings=args.set, report_path=args.report,
            observers=[terminal], record=True, view=view_wanted(args.view),
        )  # fmt: skip
    except CampaignError as error:
        print(f"arborist: {error}", file=sys.stderr)
        return None


def _tree(args: argparse.Namespace) -> int:
    import py_trees

    mission, issues = _load_valid(args)
    if issues:
        _print_issues(issues)
        return EXIT_USAGE
    output = args.output
    if args.format == "png" and output is None:
        output = args.mission.with_suffix(".png")  # beside the mission
    if output is not None and args.format != "text":
        try:
            check_writable("--output", output)
        except ValueError as error:
            print(f"arborist tree: {error}", file=sys.stderr)
            return EXIT_USAGE
        output.parent.mkdir(parents=True, exist_ok=True)
    root = _built(mission)
    if args.format == "text":
        print(py_trees.display.unicode_tree(root), end="")
        return 0
    graph = _plain_dot(py_trees.display.dot_tree(root), mission.name)
    if args.format == "dot":
        if output is None:
            print(graph.to_string())
            return 0
        try:
            output.write_text(graph.to_string(), encoding="utf-8")
        except OSError as error:
            problem = error.strerror or error
            print(f"arborist tree: cannot write {output}: {problem}", file=sys.stderr)
            return EXIT_USAGE
        return 0
    try:
        graph.write_png(str(output))
    except (OSError, FileNotFoundError, AssertionError) as error:
        print(
            f"arborist: cannot render PNG ({error}); install Graphviz ('dot'), or use --format dot",
            file=sys.stderr,
        )
        return EXIT_ERROR
    print(f"wrote {output}")
    return 0


def _plain_dot(graph, name: str):
    """py_trees' dot graph, named after the mission, with labels any font draws: no memory
    glyph (U+24C2) before composites and no '*' py_trees appends to make repeated names unique
    (the node names stay unique; only the labels change)."""
    import re

    graph.set_name(re.sub(r"\W", "_", name) or "mission")
    for node in graph.get_nodes():
        label = node.get_label()
        if label is None:
            continue
        text = label.strip('"').replace("\u24c2", "").strip().rstrip("*")
        node.set_label(f'"{text}"')
    return graph


def _registry_for(args: argparse.Namespace):
    from arborist.mission import default_registry, validate_mission

    registry = default_registry()
    _warn_problems(registry)
    if args.mission is not None:
        mission, issues = validate_mission(args.mission, registry, trust=_trust(args))
        for issue in issues:
            print(f"arborist: warning: {issue}", file=sys.stderr)
        registry = mission.registry
    return registry


def _plugins(args: argparse.Namespace) -> int:
    registry = _registry_for(args)
    by_plugin: dict[str, list] = {}
    for node_type in registry.node_types():
        by_plugin.setdefault(node_type.plugin, []).append(node_type)
    for plugin, node_types in sorted(by_plugin.items()):
        print(f"{plugin}:")
        for node_type in node_types:
            print(f"  {node_type.name}  [{node_type.kind}]  {node_type.summary}")
            for param in node_type.params.values():
                print(f"      {param.describe()}")
            for port in node_type.ports.values():
                print(f"      {port.describe()}")
            if node_type.resources:
                print(f"      commands: {', '.join(node_type.resources)}")
            codes = sorted(getattr(node_type.node_class, "failure_codes", ()))
            if codes:
                print(f"      fails with: {', '.join(codes)}")
    for name, section in registry.sections().items():
        print(f"section {name}: {section.doc}")
    return 0


def _schema(args: argparse.Namespace) -> int:
    from arborist.mission import mission_schema

    print(json.dumps(mission_schema(_registry_for(args)), indent=2, default=str))
    return 0
