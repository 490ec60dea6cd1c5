"""The live view's publisher: callers hand it state without waiting; a thread feeds meshcat.

`LiveView.publish_*` only stores the newest value of each kind of state (robot, tree, objects,
detections, ...) under a lock and wakes the thread: latest wins, nothing queues up, and the
control loop never waits on meshcat or on a browser. The thread wakes at most `rate_hz` times a
second, takes whatever changed since its last frame and lets the `Scene` send only the differences,
as one frame to the feeder process (arborist.view.feeder) that talks to meshcat. If meshcat or
the feeder fails, the view switches itself off and says why once; the run goes on.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from arborist.robot import RobotDescription
from arborist.view.arm_model import load_link_meshes
from arborist.view.scene import Scene, Sink, prepare_labels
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

DEFAULT_RATE_HZ = 60.0


@dataclass(frozen=True)
class ViewStats:
    """Counters of a LiveView: published snapshots, frames and meshcat commands sent."""

    published: int
    frames: int
    messages: int
    coalesced: int
    error: str | None


class LiveView:
    """The meshcat scene of a run, fed from a background thread at a capped rate.

    Use as a context manager or call start() and close(). `sink_factory` makes the Sink on start
    (default: a `FeederSink`, which starts the feeder process and its meshcat server; `zmq_url`
    names a meshcat server already running instead); tests pass a `RecordingSink`.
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
        self._sink: Sink | None = None
        self._scene: Scene | None = None
        self._lock = threading.Lock()
        self._sink_lock = threading.Lock()  # the thread's, lent to wait_for_browser()
        self._wake = threading.Condition(self._lock)
        self._pending: dict[str, Any] = {}
        self._published = 0
        self._coalesced = 0
        self._frames = 0
        self._busy = False
        self._stop = False
        self._error: str | None = None
        self._thread: threading.Thread | None = None
        self._layout_root: Any = None
        self._layout: TreeLayout | None = None
        self._observed_at = -math.inf
        self._world: Any = None
        self._end_frame: Callable[[], None] | None = None
        self._deferred: Any = None
        self.url: str | None = None

    # ---- lifecycle ---------------------------------------------------------------------
    def start(self) -> str:
        """Start meshcat (or the given sink) and the publisher thread; returns the browser URL."""
        if self._thread is not None:
            return self.url or ""
        meshes = load_link_meshes(self.description)
        if self._sink_factory is None:
            from arborist.view.feeder import FeederSink

            sink: Sink = FeederSink(self._zmq_url)
        else:
            sink = self._sink_factory()
        self.url = getattr(sink, "url", "(no browser: test sink)")
        self._sink = sink
        self._scene = Scene(sink, self.description, meshes)
        self._end_frame = getattr(sink, "end_frame", None)
        try:
            self._scene.build()
            if self._end_frame is not None:
                self._end_frame()
        except Exception:
            if hasattr(sink, "close"):
                sink.close()  # type: ignore[attr-defined]
            raise
        self._thread = threading.Thread(target=self._run, name="arborist-live-view", daemon=True)
        self._thread.start()
        return self.url or ""

    def close(self, timeout_s: float = 2.0) -> None:
        """Send what is pending, stop the thread and the meshcat server."""
        if self._thread is not None:
            self.flush(timeout_s)
            with self._lock:
                self._stop = True
                self._wake.notify_all()
            self._thread.join(timeout_s)
            self._thread = None
        if self._sink is not None and hasattr(self._sink, "close"):
            self._sink.close()  # type: ignore[attr-defined]
        self._sink = None

    def __enter__(self) -> LiveView:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def scene(self) -> Scene | None:
        """The scene (for inspection once flush() returned; only the thread may change it)."""
        return self._scene

    @property
    def stats(self) -> ViewStats:
        """Counters so far."""
        with self._lock:
            messages = self._scene.messages if self._scene else 0
            return ViewStats(self._published, self._frames, messages, self._coalesced, self._error)

    @property
    def error(self) -> str | None:
        """Why the view switched itself off, or None."""
        return self._error

    def wait_for_browser(self) -> None:
        """Block until a browser shows the scene (meshcat sinks only; others return at once).

        Call it before publishing, or after flush(): it shares the connection with the thread.
        """
        self.flush()
        waiter = getattr(self._sink, "wait_for_browser", None)
        if waiter is not None:
            with self._sink_lock:
                waiter()

    def flush(self, timeout_s: float = 2.0) -> bool:
        """Wait until everything published so far was sent; False on timeout or error."""
        deferred, self._deferred = self._deferred, None
        if deferred is not None:
            try:
                self._observe(deferred)
            except Exception:  # e.g. its robot was closed since: the view keeps the last frame
                pass
        deadline = time.monotonic() + timeout_s
        with self._lock:
            while (self._pending or self._busy) and self._error is None:
                left = deadline - time.monotonic()
                if left <= 0 or self._thread is None:
                    return False
                self._wake.wait(min(left, 0.05))
            return self._error is None

    # ---- publishing (any thread, never blocks on meshcat) --------------------------------
    def _put(self, kind: str, value: Any) -> None:
        with self._lock:
            if self._error is not None:
                return
            if kind in self._pending:
                self._coalesced += 1
            self._pending[kind] = value
            self._published += 1
            self._wake.notify_all()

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
        A fast loop ticks far more often than the view draws: a snapshot arriving within half a
        frame period of the last one read is only kept (one assignment) and read by flush() or
        close() if no later one comes, so the observer costs the loop almost nothing.
        """
        now = time.monotonic()
        if now - self._observed_at < 0.5 / self.rate_hz:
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
        if view.statuses is not None:
            self.publish_tree(view.statuses)
        elif view.root is not None:
            self.publish_tree(statuses_from_root(view.root))
        if self._world is not None:
            self.publish_objects(self._world.objects)

    # ---- the thread --------------------------------------------------------------------
    def _run(self) -> None:
        """Frames: take what is pending, send the differences, sleep out the frame period.

        Each blocking call hands the interpreter lock to the control loop and costs this thread
        up to the switch interval to get it back while the loop runs, so a frame blocks only
        twice: one pipe write (in the feeder sink) and one plain sleep; it waits on the condition
        only when nothing was published during the sleep.
        """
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
                    self._apply(pending)
                    if self._end_frame is not None:
                        self._end_frame()
            except Exception as error:  # the view must never take the run down
                with self._lock:
                    self._error = f"{type(error).__name__}: {error}"
                    self._busy = False
                    self._pending = {}
                    self._wake.notify_all()
                print(f"arborist: live view stopped: {self._error}", file=sys.stderr)
                return
            with self._lock:
                self._frames += 1
                self._busy = False
                self._wake.notify_all()
                stopping = self._stop
            delay = period - (time.monotonic() - started)
            if delay > 0 and not stopping:
                time.sleep(delay)

    def _apply(self, pending: dict[str, Any]) -> None:
        scene = self._scene
        assert scene is not None
        if "table" in pending:
            scene.update_table(pending["table"])
        if "layout" in pending:
            scene.set_tree(pending["layout"])
        if "robot" in pending:
            q, opening = pending["robot"]
            scene.update_arm(q, opening)
        if "statuses" in pending:
            scene.update_tree(pending["statuses"])
        if "bins" in pending:
            scene.update_bins(pending["bins"])
        if "objects" in pending:
            scene.update_objects(pending["objects"])
        if "camera" in pending:
            scene.update_camera(pending["camera"])
        if "detections" in pending:
            scene.update_detections(pending["detections"])
        if "trajectory" in pending:
            scene.update_trajectory(pending["trajectory"])
