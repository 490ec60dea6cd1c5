"""What `arborist run` adds for the view: unless --no-view, the live view.

    observers = [terminal_view, *run_observers(mission.robot, report_path, view=args.view)]
    live = live_view_of(observers)            # the LiveView or None
    if live and world: live.follow_world(world)

A LiveView is a tick observer with close(); the run closes it at its end. The recording
(arborist.recording.RunRecorder) is made by MissionRun itself.

`arborist run` keeps the view up after the run ends (`--hold`):

    with ViewHold() as hold:        # views started inside are kept open by their close()
        result = run_mission(..., view=True)
    ...print the summary...
    hold.wait(seconds)              # None: until Ctrl-C; then the views really close
"""

from __future__ import annotations

import math
import sys
import time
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
        if ViewHold.active is not None:
            live.hold_by(ViewHold.active)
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


class ViewHold:
    """Keeps the live views started inside its `with` block open after their run closes them,
    until `wait()` ends: for watching the last frame of a run that ended."""

    active: ViewHold | None = None

    def __init__(self) -> None:
        self.views: list[LiveView] = []

    def __enter__(self) -> ViewHold:
        ViewHold.active = self
        return self

    def __exit__(self, *exc: object) -> None:
        ViewHold.active = None
        if exc[0] is not None:
            self.release()

    def keep(self, view: LiveView) -> None:
        """A view closed by its run: kept open until release()."""
        if view not in self.views:
            self.views.append(view)

    def wait(self, seconds: float | None, out: TextIO | None = None) -> None:
        """Serve the kept views for `seconds` (None or inf: until Ctrl-C), then close them.

        Ctrl-C (KeyboardInterrupt) ends the wait quietly; nothing is waited for without a view.
        """
        try:
            if not self.views or (seconds is not None and seconds <= 0):
                return
            urls = ", ".join(v.url or "" for v in self.views)
            until = (
                "Ctrl-C" if seconds is None or math.isinf(seconds) else f"{seconds:g} s or Ctrl-C"
            )
            print(f"live view kept up at {urls} until {until} (--no-hold: end at once)",
                  file=out or sys.stdout, flush=True)  # fmt: skip
            deadline = math.inf if seconds is None else time.monotonic() + seconds
            while time.monotonic() < deadline:
                time.sleep(min(0.5, max(0.0, deadline - time.monotonic())))
        except KeyboardInterrupt:
            pass
        finally:
            self.release()

    def release(self) -> None:
        """Close every kept view."""
        views, self.views = self.views, []
        for view in views:
            view.release()
