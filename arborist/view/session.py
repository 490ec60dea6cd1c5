"""What `arborist run` adds for the view: the tree recorder and, unless --no-view, the live view.

    observers = [terminal_view, *run_observers(mission.robot, report_path, view=args.view)]
    ...connect(device, ..., telemetry=run_files(report_path).telemetry)...
    live = live_view_of(observers)            # the LiveView or None, e.g. for context.view
    if live and world: live.follow_world(world)

Both are tick observers with close(); the run closes them at its end.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TextIO

from arborist.robot import RobotDescription
from arborist.view.arm_model import ArmModelError
from arborist.view.backend import ViewError
from arborist.view.publisher import LiveView
from arborist.view.recorder import TreeRecorder, run_files


def run_observers(
    description: RobotDescription,
    report_path: str | Path,
    *,
    view: bool = True,
    out: TextIO | None = None,
) -> list[Callable[[Any], None]]:
    """The tree recorder (<run>.tree.jsonl beside the report) and, if view, a started LiveView.

    The view's URL is printed to `out` (default stdout). A view that cannot start (meshcat fails,
    or a bad `mesh:` entry in the description) is reported on stderr and left out: the run goes
    on without it.
    """
    observers: list[Callable[[Any], None]] = [TreeRecorder(run_files(report_path).tree)]
    if view:
        live = LiveView(description)
        try:
            url = live.start()
        except (ViewError, ArmModelError) as error:
            print(f"arborist: no live view: {error}", file=sys.stderr)
        else:
            print(f"live view: {url}", file=out or sys.stdout, flush=True)
            observers.append(live)
    return observers


def live_view_of(observers: Iterable[Any]) -> LiveView | None:
    """The LiveView among a run's observers, or None (--no-view, or it could not start)."""
    return next((o for o in observers if isinstance(o, LiveView)), None)
