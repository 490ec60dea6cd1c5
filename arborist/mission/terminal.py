"""The terminal view of a run: a live rich tree on a TTY, concise status lines otherwise.

Both are tick observers (`TerminalView(...)` is passed to run_mission), so they see exactly what
other observers see and stay off the control path when nothing changed.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

import py_trees
from py_trees.common import Status
from rich.console import Console
from rich.live import Live
from rich.text import Text
from rich.tree import Tree

from arborist.mission.run import TickSnapshot

STYLES = {
    Status.SUCCESS: ("✔", "green"),
    Status.FAILURE: ("✘", "red"),
    Status.RUNNING: ("…", "yellow"),
    Status.INVALID: ("·", "dim"),
}


def _label(node: py_trees.behaviour.Behaviour, status: Status) -> Text:
    glyph, style = STYLES[status]
    kind = getattr(node, "arborist_type", type(node).__name__)
    text = Text(f"{glyph} ", style=style)
    text.append(node.name, style="bold" if status is Status.RUNNING else "")
    if kind != node.name:
        text.append(f" ({kind})", style="dim")
    if node.feedback_message and status is not Status.INVALID:
        text.append(f"  {node.feedback_message}", style="dim")
    return text


def render_tree(root: py_trees.behaviour.Behaviour, statuses: dict[Any, Status]) -> Tree:
    """A rich Tree of the behaviour tree with each node's status glyph and feedback."""

    def add(parent: Tree, node: py_trees.behaviour.Behaviour) -> None:
        branch = parent.add(_label(node, statuses.get(node.id, node.status)))
        for child in node.children:
            add(branch, child)

    tree = Tree(_label(root, statuses.get(root.id, root.status)))
    for child in root.children:
        add(tree, child)
    return tree


class TerminalView:
    """Tick observer for the terminal. live=None picks the rich view when `stream` is a TTY.

    Line mode prints one line per node that starts (`   1.000 s  started  wait 'Grasp'`) and
    one each time it finishes (`   1.240 s  SUCCESS  wait 'Grasp'`; a node that starts and ends
    in one tick gets only the latter); it reads only the tick's changes, so its cost follows
    what happened, not the tree's size.
    """

    def __init__(self, stream: TextIO | None = None, live: bool | None = None, refresh_s=0.1):
        self.stream = stream or sys.stdout
        self.live_mode = self.stream.isatty() if live is None else live
        self.refresh_s = refresh_s
        self._last: dict[Any, Status] = {}
        self._live: Live | None = None
        self._shown_at = 0.0

    def __call__(self, snapshot: TickSnapshot) -> None:
        if self.live_mode:
            self._draw(snapshot)
        else:
            self._lines(snapshot)

    def _draw(self, snapshot: TickSnapshot) -> None:
        now = time.monotonic()
        if self._live is None:
            console = Console(file=self.stream)
            self._live = Live(console=console, auto_refresh=False, transient=False)
            self._live.start()
        elif now - self._shown_at < self.refresh_s and snapshot.root.status is Status.RUNNING:
            return
        self._shown_at = now
        tree = render_tree(snapshot.root, snapshot.statuses)
        tree.label.append(f"   t = {snapshot.time_s:.2f} s, tick {snapshot.tick}", style="dim")
        self._live.update(tree, refresh=True)

    def _lines(self, snapshot: TickSnapshot) -> None:
        changes = snapshot.changes
        if changes is None:  # a snapshot from elsewhere: compare every node
            changes = self._diff(snapshot)
            nodes = [snapshot.nodes[key] for key, _ in changes]
        else:
            nodes = [snapshot.index.nodes[number] for number, _ in changes]
        for node, (_, status) in zip(nodes, changes, strict=True):
            if status is Status.INVALID:
                continue
            kind = getattr(node, "arborist_type", type(node).__name__)
            if status is Status.RUNNING:  # started (one that ends in the same tick: its end only)
                print(f"{snapshot.time_s:9.3f} s  started  {kind} '{node.name}'", file=self.stream)
                continue
            note = f"  {node.feedback_message}" if node.feedback_message else ""
            print(
                f"{snapshot.time_s:9.3f} s  {status.name:<7}  {kind} '{node.name}'{note}",
                file=self.stream,
            )

    def _diff(self, snapshot: TickSnapshot) -> list[tuple[Any, Status]]:
        changed = [(key, s) for key, s in snapshot.statuses.items() if self._last.get(key) != s]
        self._last = dict(snapshot.statuses)
        return changed

    def close(self) -> None:
        """Stop the live display (the last frame stays on screen)."""
        if self._live is not None:
            self._live.stop()
            self._live = None
