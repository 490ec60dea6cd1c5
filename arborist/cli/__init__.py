"""The `arborist` command: one subcommand module per concern.

Each module named in COMMAND_MODULES defines `register(subparsers)`, which adds its subcommands
and sets `handler=` on each; a handler takes the parsed arguments and returns the exit status.
Modules import heavy dependencies (OpenCV, py_trees, the simulator) inside their handlers, so that
`arborist --help` stays fast.

Exit codes, for every command: 0 success, 1 mission failure or timeout, 2 invalid input (a
mission, a file, an option), 3 device or runtime error, 4 a report could not be written,
130 SIGINT (Ctrl-C), 143 SIGTERM, 129 SIGHUP. Whatever goes wrong, the command ends with a
message naming what and where, never a traceback (ARBORIST_DEBUG=1 prints one for a bug).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from arborist import __version__
from arborist.exitcodes import EXIT_ERROR, EXIT_OK, EXIT_USAGE

COMMAND_MODULES: tuple[str, ...] = (
    "calibrate",
    "mission",
    "device",
    "replay",
    "recording",
    "tune",
    "campaign",
)

DEBUG_ENV = "ARBORIST_DEBUG"


class DefaultsHelpFormatter(argparse.HelpFormatter):
    """Adds "(default: X)" to an option's help unless the help already names its default, or
    the default says nothing (None, a flag's False/True, an empty list)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        default = action.default
        if (
            "default" in text
            or not action.option_strings
            or default is None
            or default is argparse.SUPPRESS
            or isinstance(default, bool)
            or default == []
        ):
            return text
        return f"{text} (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    """arborist's parsers (every subcommand's too): help shows the defaults."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", DefaultsHelpFormatter)
        super().__init__(*args, **kwargs)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser, every subcommand registered.

    Given the command line (`argv`; None: build it whole), only the module of the command it
    names registers its options; the other modules' commands are there by name and help alone
    (all that the list of commands and argparse's check of the name read). Building every
    option of every command is most of what `arborist validate` spends in argparse (~10 ms).
    """
    parser = _Parser(
        prog="arborist",
        description="Behaviour-tree missions for a robot-arm work cell (RBE 3001 arm).",
    )
    parser.add_argument("--version", action="version", version=f"arborist {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    modules = [importlib.import_module(f"arborist.cli.{name}") for name in COMMAND_MODULES]
    chosen = None if argv is None else _command_of(argv)
    for module in modules:
        outline = _CommandList()
        if chosen is not None:
            module.register(outline)
        if chosen is None or chosen in outline.names:
            module.register(subparsers)
        else:
            for name, options in outline.commands:
                subparsers.add_parser(name, **options)
    return parser


def _command_of(argv: Sequence[str]) -> str | None:
    """The command the command line names (its first word that is not an option), or None."""
    return next((word for word in argv if not word.startswith("-")), None)


class _Ignored:
    """Stands in for a parser, group or action while a module's commands are only listed."""

    def __getattr__(self, name: str) -> _Ignored:
        return self

    def __call__(self, *args: object, **kwargs: object) -> _Ignored:
        return self


class _CommandList:
    """Takes a module's `register()` to learn its commands' names and help, building nothing."""

    def __init__(self) -> None:
        self.commands: list[tuple[str, dict]] = []

    @property
    def names(self) -> set[str]:
        return {name for name, options in self.commands} | {
            alias for _, options in self.commands for alias in options.get("aliases", ())
        }

    def add_parser(self, name: str, **options: object) -> _Ignored:
        self.commands.append((name, options))
        return _Ignored()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `arborist` command; returns the process exit status."""
    from arborist import signals

    with signals.handled():
        try:
            words = sys.argv[1:] if argv is None else list(argv)
            args = build_parser(words).parse_args(words)
            return int(args.handler(args))
        except BaseException as error:
            return _exit_status(error)


def _exit_status(error: BaseException) -> int:
    """The exit status (and one line on stderr) for what escaped a command's handler."""
    from arborist import signals

    debug = os.environ.get(DEBUG_ENV, "").strip() not in ("", "0")
    if debug:
        import traceback

        traceback.print_exception(error)
    if isinstance(error, KeyboardInterrupt | signals.Terminated) or signals.received():
        signum = signals.signal_of(error)
        print(f"arborist: {signals.describe(signum)}", file=sys.stderr)
        return signals.exit_code(signum)
    if isinstance(error, SystemExit):  # argparse: --help (0) or a usage error (2)
        code = error.code
        return code if isinstance(code, int) and code in (EXIT_OK, EXIT_USAGE) else EXIT_USAGE
    if isinstance(error, BrokenPipeError):
        return EXIT_OK
    if not debug:
        kind = type(error).__name__
        text = " ".join(str(error).split())[:300]
        print(
            f"arborist: error: {kind}: {text} (a bug in arborist or a plugin; {DEBUG_ENV}=1 shows "
            "where)",
            file=sys.stderr,
        )
    return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
