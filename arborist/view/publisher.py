"""The live view's publisher: callers hand it state without waiting; the feeder draws it.

`LiveView.publish_*` only stores the newest value of each kind of state (robot, tree, objects,
detections, ...): latest wins, nothing queues up, and the control loop never waits on meshcat
or on a browser. By default the value is pickled straight into the feeder process's shared
state board (arborist.view.feeder), on the caller's thread: a few µs, no system call, and no
thread of this process that would compete with the control loop for the interpreter lock. The
feeder owns the `Scene` (forward kinematics, diffs, labels) and meshcat, and draws what changed
at most `rate_hz` times a second. With a test sink (`sink_factory`) the Scene runs in this
process instead, fed by a background thread at the same cap. If meshcat or the feeder fails,
the view switches itself off and says why once; the run goes on.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from arborist.robot import RobotDescription
from arborist.view.arm_model import load_link_meshes
from arborist.view.tree_panel import TreeLayout, statuses_from_root
from arborist.view.world_state import (
    BinState,
    CameraState,
    Detection,
    ObjectState,
    TableState,
    bins_from,
    camera_from,
    objects_from,
    table_from,
)

if TYPE_CHECKING:  # the Scene (meshcat) is imported where a view draws in this process
    from arborist.view.scene import Scene, Sink

DEFAULT_RATE_HZ = 60.0
#: how often publishing checks that the feeder still lives (s): a system call, so rarely
CHECK_S = 0.5


@dataclass(frozen=True)
class ViewStats:
    """Counters of a LiveView: published snapshots, frames and meshcat commands sent."""

    published: int
    frames: int
    messages: int
    coalesced: int
    error: str | None


class LocalScene:
    """Frames applied to a Scene in this process, on a given Sink (tests, headless tools)."""

    def __init__(self, sink: Sink, description: RobotDescription, meshes: Mapping[int, Any]):
        from arborist.view.scene import Scene

        self.sink = sink
        self.scene = Scene(sink, description, meshes)
        self.url: str = getattr(sink, "url", "(no browser: test sink)")
        self._end_frame: Callable[[], None] | None = getattr(sink, "end_frame", None)
        try:
            self.scene.build()
            if self._end_frame is not None:
                self._end_frame()
        except Exception:
            self.close()
            raise

    def apply(self, state: Mapping[str, Any]) -> None:
        """Apply one frame of raw state to the scene."""
        from arborist.view.scene import apply_state

        apply_state(self.scene, state)
        if self._end_frame is not None:
            self._end_frame()

    def wait_for_browser(self) -> None:
        """Block until a browser shows the scene, if the sink can tell; else return at once."""
        waiter = getattr(self.sink, "wait_for_browser", None)
        if waiter is not None:
            waiter()

    def close(self) -> None:
        """Close the sink, if it can be closed."""
        if hasattr(self.sink, "close"):
            self.sink.close()  # type: ignore[attr-defined]


class LiveView:
    """The meshcat scene of a run, drawn at a capped rate off the caller's thread.

    Use as a context manager or call start() and close(). By default start() launches the
    feeder process (and its meshcat server; `zmq_url` names a meshcat server already running
    instead), which owns the Scene and draws the newest published state at most `rate_hz` times
    a second. `sink_factory` makes a Sink on start instead: the Scene then runs in this
    process, fed by a background thread at the same cap (tests pass a `RecordingSink` and
    inspect `scene`).
    """

    def __init__(
        self,
        description: RobotDescription | None = None,
        *,
        rate_hz: float = DEFAULT_RATE_HZ,
        sink_factory: Callable[[], Sink] | None = None,
        zmq_url: str | None = None,
    ):
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        self.description = description or RobotDescription.default()
        self.rate_hz = float(rate_hz)
        self._sink_factory = sink_factory
        self._zmq_url = zmq_url
        self._sink: Any = None  # the FeederLink, or the LocalScene of a sink_factory view
        self._local: LocalScene | None = None
        self._scene: Scene | None = None  # the LocalScene's, kept after close() for inspection
        self._lock = threading.Lock()
        self._sink_lock = threading.Lock()  # the thread's, lent to wait_for_browser()
        self._wake = threading.Condition(self._lock)
        self._pending: dict[str, Any] = {}
        self._published = 0
        self._coalesced = 0
        self._frames = 0
        self._messages = 0
        self._busy = False
        self._stop = False
        self._started = False
        self._checked_at = 0.0
        self._error: str | None = None
        self._thread: threading.Thread | None = None
        self._layout_root: Any = None
        self._layout: TreeLayout | None = None
        self._observed_at = -math.inf
        self._world: Any = None
        self._deferred: Any = None
        self._holder: Any = None
        self.url: str | None = None
        # From snapshots that carry their tick's changes: row ids by node number (made once per
        # tree), the rows changed since the last look, and those sent but maybe not yet drawn.
        self._tree_index: Any = None
        self._row_ids: list[str] = []
        self._changed_rows: dict[str, str] = {}
        self._unconfirmed_rows: dict[str, str] = {}

    # ---- lifecycle ---------------------------------------------------------------------
    def start(self) -> str:
        """Start the feeder and meshcat (or the given sink and a thread); returns the URL."""
        if self._started:
            return self.url or ""
        meshes = load_link_meshes(self.description)  # a bad mesh entry fails here, in the caller
        if self._sink_factory is None:
            from arborist.view.feeder import FeederLink

            self._sink = FeederLink(self.description, meshes, self._zmq_url, self.rate_hz)
        else:
            self._local = LocalScene(self._sink_factory(), self.description, meshes)
            self._sink = self._local
            self._scene = self._local.scene
            self._thread = threading.Thread(
                target=self._run, name="arborist-live-view", daemon=True
            )
            self._thread.start()
        with self._lock:  # state published before start() goes out now
            pending, self._pending = self._pending, {}
        self._started = True
        self.url = self._sink.url
        for kind, value in pending.items():
            self._put(kind, value)
        return self.url or ""

    def hold_by(self, holder: Any) -> None:
        """Let `holder` (an arborist.view.session.ViewHold) keep this view open after close():
        close() then draws what is pending and hands the view to holder.keep(); release()
        closes it."""
        self._holder = holder

    def release(self, timeout_s: float = 2.0) -> None:
        """Close the view even if a holder keeps it."""
        self._holder = None
        self.close(timeout_s)

    def close(self, timeout_s: float = 2.0) -> None:
        """Draw what is pending, then stop the thread or the feeder and the meshcat server
        (unless a holder keeps the view open: see hold_by)."""
        if self._sink is None:
            return
        self.flush(timeout_s)
        if self._holder is not None:
            self._holder.keep(self)
            return
        if self._thread is not None:
            with self._lock:
                self._stop = True
                self._wake.notify_all()
            self._thread.join(timeout_s)
            self._thread = None
        if self._local is None:  # keep the feeder's counters for stats after close()
            self._frames, self._messages = self._sink.frames, self._sink.messages
        self._sink.close()
        self._sink = None
        self._started = False

    def __enter__(self) -> LiveView:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def scene(self) -> Scene | None:
        """The scene, when it runs in this process (a `sink_factory` view), else None.

        For inspection once flush() returned; only the thread may change it.
        """
        return self._scene

    @property
    def stats(self) -> ViewStats:
        """Counters so far."""
        with self._lock:
            if self._local is not None:
                frames, messages = self._frames, self._local.scene.messages
            elif self._sink is not None:
                frames, messages = self._sink.frames, self._sink.messages
            else:
                frames, messages = self._frames, self._messages
            return ViewStats(self._published, frames, messages, self._coalesced, self._error)

    @property
    def error(self) -> str | None:
        """Why the view switched itself off, or None."""
        return self._error

    def wait_for_browser(self) -> None:
        """Block until a browser shows the scene (meshcat only; test sinks return at once)."""
        self.flush()
        if self._sink is not None:
            with self._sink_lock:
                self._sink.wait_for_browser()

    def flush(self, timeout_s: float = 10.0) -> bool:
        """Wait until everything published so far was drawn; False on timeout or error.

        It returns as soon as the frame is drawn (0.1 s for a new scene on a quiet machine); the
        timeout is for a machine so busy that the view, which yields to everything, draws slowly.
        """
        deferred, self._deferred = self._deferred, None
        if deferred is not None:
            try:
                self._observe(deferred)
            except Exception:  # e.g. its robot was closed since: the view keeps the last frame
                pass
        deadline = time.monotonic() + timeout_s
        with self._lock:
            while self._error is None and not self._drawn():
                left = deadline - time.monotonic()
                if left <= 0 or self._sink is None:
                    return False
                self._wake.wait(min(left, 0.005))
            return self._error is None

    def _drawn(self) -> bool:
        """Everything published was drawn (call with the lock held; checks the feeder lives)."""
        if self._local is not None:
            return not self._pending and not self._busy
        if self._sink is None:
            return not self._pending
        try:
            self._sink.check()
        except Exception as error:
            self._fail(error)
            return False
        return self._sink.all_applied()

    def _fail(self, error: Exception) -> None:
        """Switch the view off and say why, once (call with the lock held)."""
        if self._error is None:
            self._error = f"{type(error).__name__}: {error}"
            print(f"arborist: live view stopped: {self._error}", file=sys.stderr)
        self._busy = False
        self._pending = {}
        self._wake.notify_all()

    # ---- publishing (any thread, never blocks on meshcat) --------------------------------
    def _put(self, kind: str, value: Any) -> None:
        """Keep the newest value of a kind: on the feeder's board, or for the thread."""
        with self._lock:
            if self._error is not None:
                return
            self._published += 1
            if self._local is not None or not self._started:
                if kind in self._pending:
                    self._coalesced += 1
                self._pending[kind] = value
                self._wake.notify_all()
                return
            try:  # a pickle and a memory copy: no system call, no thread woken
                self._coalesced += self._sink.publish(kind, value)
                now = time.monotonic()
                if now - self._checked_at >= CHECK_S:
                    self._checked_at = now
                    self._sink.check()
            except Exception as error:  # the view must never take the run down
                self._fail(error)

    def publish_robot(self, q_rad: Any, gripper_opening: float | None = None) -> None:
        """The arm's joint angles (rad) and, if known, the gripper opening 0 (closed)..1 (open)."""
        self._put("robot", (np.array(q_rad, dtype=float), gripper_opening))

    def set_tree(self, tree: Any) -> None:
        """The tree to show: a py_trees root or a TreeLayout (rebuilt only when it changes)."""
        if isinstance(tree, TreeLayout):
            layout = tree
        else:
            if tree is self._layout_root and self._layout is not None:
                return
            layout = TreeLayout.from_root(tree)
            self._layout_root = tree
        if layout != self._layout:
            self._layout = layout
            if self._local is not None or self._sink_factory is not None:
                from arborist.view.scene import prepare_labels

                prepare_labels(layout)  # here, once: cv2 calls hand the lock over many times
            self._put("layout", layout)

    def publish_tree(self, statuses: Mapping[Any, Any] | Any) -> None:
        """Node statuses by id or name, or a py_trees root (its layout is set when new)."""
        if not isinstance(statuses, Mapping):
            self.set_tree(statuses)
            statuses = statuses_from_root(statuses)
        self._put("statuses", dict(statuses))

    def publish_objects(self, objects: Iterable[ObjectState | Any]) -> None:
        """The world's objects (ObjectState or world objects with position, colour, size)."""
        self._put("objects", objects_from(objects))

    def publish_bins(self, bins: Iterable[BinState | Any]) -> None:
        """The world's bins."""
        self._put("bins", bins_from(bins))

    def publish_table(self, table: TableState | Any) -> None:
        """The table's size and place (a TableState or an arborist.world Table)."""
        self._put("table", table_from(table))

    def publish_world(self, world: Any) -> None:
        """Table, objects and bins of an arborist.world World (call again when objects move)."""
        self.publish_table(world.table)
        self.publish_bins(world.bins)
        self.publish_objects(world.objects)

    def follow_world(self, world: Any) -> None:
        """Draw this arborist.world World now, and re-read its objects with every tick observed.

        Objects the skills move or pick up (`held`) then move in the view; the scene sends only
        the objects whose pose changed.
        """
        self._world = world
        self.publish_world(world)

    def publish_camera(self, camera: CameraState | Any) -> None:
        """The camera whose view pyramid is drawn (a CameraState or a vision PinholeCamera)."""
        self._put("camera", camera_from(camera))

    def publish_detections(self, detections: Iterable[Detection]) -> None:
        """What vision found, as markers."""
        self._put("detections", tuple(detections))

    def publish_trajectory(self, points_m: Any) -> None:
        """The planned tool path (N, 3) m; an empty array clears it."""
        self._put("trajectory", np.array(points_m, dtype=float).reshape(-1, 3))

    def __call__(self, snapshot: Any) -> None:
        """A LiveView is itself a mission tick observer (with close())."""
        self.observe_tick(snapshot)

    def observe_tick(self, snapshot: Any) -> None:
        """A mission tick observer: publishes the snapshot's robot status and node statuses.

        Reads `status` / `robot_status` (with `.q`, `.gripper_opening`), `root` / `tree` (a py_trees
        root) and `statuses` / `node_statuses` (by id or name) from the snapshot, whichever exist.
        A fast loop ticks far more often than the view draws: a snapshot arriving within a frame
        period of the last one read is only kept (one assignment) and read by flush() or close()
        if no later one comes, so the observer costs the loop almost nothing. (The feeder draws
        as soon as new state is there and a frame period has passed, so reading one snapshot
        per period still gives it nearly `rate_hz` frames a second.)
        """
        changes = getattr(snapshot, "changes", None)
        if changes:
            index = snapshot.index
            if index is not self._tree_index:
                self._tree_index = index
                self._row_ids = [str(node.id) for node in index.nodes]
                self._changed_rows, self._unconfirmed_rows = {}, {}
            ids, changed = self._row_ids, self._changed_rows
            for number, status in changes:
                changed[ids[number]] = status.value
        now = time.monotonic()
        if now - self._observed_at < 1.0 / self.rate_hz:
            self._deferred = snapshot
            return
        self._observed_at = now
        self._deferred = None
        self._observe(snapshot)

    def _observe(self, snapshot: Any) -> None:
        from arborist.view.snapshot import read_snapshot

        view = read_snapshot(snapshot)
        if view.root is not None:
            self.set_tree(view.root)
        if view.q_rad is not None:
            self.publish_robot(view.q_rad, view.gripper_opening)
        if view.changes is not None:
            self._publish_changed_rows()
        elif view.statuses is not None:
            self.publish_tree(view.statuses)
        elif view.root is not None:
            self.publish_tree(statuses_from_root(view.root))
        if self._world is not None:
            self.publish_objects(self._world.objects)

    def _publish_changed_rows(self) -> None:
        """Send the rows changed since the panel was last known drawn (latest wins on the
        board, so rows sent in a value the feeder may have skipped go again): the cost follows
        the changes, not the tree."""
        if not self._changed_rows:
            return
        if self._unconfirmed_rows and self._everything_drawn():
            self._unconfirmed_rows = {}
        self._unconfirmed_rows.update(self._changed_rows)
        self._changed_rows = {}
        self._put("statuses", dict(self._unconfirmed_rows))

    def _everything_drawn(self) -> bool:
        """Whether the scene drew every value published so far (no waiting)."""
        with self._lock:
            if self._local is not None:
                return not self._pending and not self._busy
            if self._sink is None:
                return False
            try:
                return bool(self._sink.all_applied())
            except Exception:  # a failing feeder is reported by the next publish
                return False

    # ---- the thread (sink_factory views only) -------------------------------------------
    def _run(self) -> None:
        """Frames: take what is pending, apply the differences, sleep out the frame period."""
        assert self._local is not None
        period = 1.0 / self.rate_hz
        while True:
            with self._lock:
                while not self._pending and not self._stop:
                    self._wake.wait()
                if self._stop and not self._pending:
                    return
                pending, self._pending = self._pending, {}
                self._busy = True
            started = time.monotonic()
            try:
                with self._sink_lock:
                    self._local.apply(pending)
            except Exception as error:  # the view must never take the run down
                with self._lock:
                    self._fail(error)
                return
            with self._lock:
                self._frames += 1
                self._busy = False
                self._wake.notify_all()
                stopping = self._stop
            delay = period - (time.monotonic() - started)
            if delay > 0 and not stopping:
                time.sleep(delay)
