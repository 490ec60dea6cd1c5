"""What `arborist run` adds for the view: unless --no-view, the live view.

    observers = [terminal_view, *run_observers(mission.robot, report_path, view=args.view)]
    live = live_view_of(observers)            # the LiveView or None
    if live and world: live.follow_world(world)

A LiveView is a tick observer with close(); the run closes it at its end. The recording
(arborist.recording.RunRecorder) is made by MissionRun itself.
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


def run_observers(
    description: RobotDescription,
    report_path: str | Path,
    *,
    view: bool = True,
    out: TextIO | None = None,
) -> list[Callable[[Any], None]]:
    """A started LiveView, if view (else nothing). `report_path` is where the run records.

    The view's URL is printed to `out` (default stdout). A view that cannot start (meshcat fails,
    or a bad `mesh:` entry in the description) is reported on stderr and left out: the run goes
    on without it.
    """
    observers: list[Callable[[Any], None]] = []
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
