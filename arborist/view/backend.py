"""The meshcat connection: starts meshcat's server process and sends it scene commands.

meshcat-python sends each command on a ZeroMQ REQ socket and waits for the server's "ok" before
the next. On a busy machine every such round trip waits twice for the scheduler (the feeder and
the server run at low priority): beside two busy processes a 154-command scene took 2.4-3 s to
draw that way. So `MeshcatSink` sends a frame's commands on a DEALER socket without waiting (the
server's REP socket answers them in order) and `end_frame()` collects the answers: one wait per
frame, and the same scene drew in about 1 s. At most MAX_IN_FLIGHT commands go unanswered.
The live view runs it inside its feeder process (arborist.view.feeder), one thread at a time.
Timeouts on the socket make a dead server an error (`ViewError`) instead of a hang; a browser
that is not connected costs nothing (the server just keeps the scene for when one connects).
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import time
from typing import Any

import numpy as np

SOCKET_TIMEOUT_MS = 3000
MAX_IN_FLIGHT = 256
"""The most commands sent and not yet answered: end_frame() is called before more go."""
SERVER_START_S = 20.0
VIEW_HOST_ENV = "ARBORIST_VIEW_HOST"
"""The address the view's web server listens on (`arborist run --view-host`); default
127.0.0.1. Anything else shows the cell to whoever can reach that address."""


class ViewError(RuntimeError):
    """The live view could not start or lost its meshcat server."""


def view_host() -> str:
    """The web server's listening address: ARBORIST_VIEW_HOST, else 127.0.0.1."""
    return os.environ.get(VIEW_HOST_ENV, "").strip() or "127.0.0.1"


def start_server(web_host: str | None = None) -> tuple[subprocess.Popen, str]:
    """Start arborist's meshcat server (web side on web_host, ZeroMQ on loopback; it dies with
    this process); returns the process and its ZeroMQ URL."""
    from arborist.view.lifetime import PARENT_ARG

    args = [sys.executable, "-m", "arborist.view.meshcat_server"]
    args += ["--web-host", web_host or view_host(), PARENT_ARG, str(os.getpid())]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + SERVER_START_S
    assert proc.stdout is not None
    zmq_url = None
    import select

    while zmq_url is None:
        ready, _, _ = select.select([proc.stdout], [], [], max(0.0, deadline - time.monotonic()))
        line = proc.stdout.readline().decode("utf-8", "replace").strip() if ready else ""
        if line.startswith("zmq_url="):
            zmq_url = line.removeprefix("zmq_url=")
        elif not ready or (not line and proc.poll() is not None):
            proc.kill()
            proc.wait()
            raise ViewError(f"the meshcat server did not start (exit status {proc.returncode})")
    return proc, zmq_url


class MeshcatSink:
    """Scene commands to a meshcat server (started here unless zmq_url names a running one).

    The server started here listens on view_host() (127.0.0.1 unless ARBORIST_VIEW_HOST says
    otherwise) and dies with this process.
    """

    def __init__(self, zmq_url: str | None = None, timeout_ms: int = SOCKET_TIMEOUT_MS):
        try:
            import meshcat
            import zmq
            from meshcat import commands
            from meshcat.path import Path
        except ImportError as error:  # pragma: no cover - meshcat is a dependency
            raise ViewError(f"the live view needs meshcat: {error}") from None
        self._zmq = zmq
        self._commands = commands
        self._path_type = Path
        self._paths: dict[str, Any] = {}
        self._server: subprocess.Popen | None = None
        if zmq_url is None:
            self._server, zmq_url = start_server()
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                self._vis = meshcat.Visualizer(zmq_url=zmq_url)
        except Exception as error:
            self._stop_server()
            raise ViewError(f"could not start the meshcat server: {error}") from error
        self._window = self._vis.window
        socket = self._window.zmq_socket
        socket.setsockopt(zmq.RCVTIMEO, timeout_ms)
        socket.setsockopt(zmq.SNDTIMEO, timeout_ms)
        socket.setsockopt(zmq.LINGER, 0)
        import umsgpack  # meshcat's packer (u-msgpack-python, a meshcat dependency)

        self._pack = umsgpack.packb
        self._commands_socket = self._window.context.socket(zmq.DEALER)
        for option, value in ((zmq.RCVTIMEO, timeout_ms), (zmq.SNDTIMEO, timeout_ms)):
            self._commands_socket.setsockopt(option, value)
        self._commands_socket.setsockopt(zmq.LINGER, 0)
        self._commands_socket.connect(self._window.zmq_url)
        self._in_flight = 0
        self.url: str = self._vis.url()
        self.zmq_url: str = self._window.zmq_url
        proc = self._server
        self.server_pid: int | None = proc.pid if proc is not None else None

    def _path(self, path: str) -> Any:
        cached = self._paths.get(path)
        if cached is None:
            cached = self._path_type(tuple(p for p in path.split("/") if p))
            self._paths[path] = cached
        return cached

    def _send(self, command: Any) -> None:
        """Send one command without waiting for its answer (end_frame() collects them)."""
        if self._in_flight >= MAX_IN_FLIGHT:
            self.end_frame()
        data = command.lower()
        frames = [b"", data["type"].encode(), data["path"].encode(), self._pack(data)]
        try:
            self._commands_socket.send_multipart(frames)
        except self._zmq.ZMQError as error:
            raise ViewError(f"meshcat server at {self.zmq_url} did not answer: {error}") from None
        self._in_flight += 1

    def end_frame(self) -> None:
        """Wait until the server has answered every command sent; ViewError if it does not
        answer within the socket timeout or refuses one."""
        while self._in_flight:
            try:
                reply = self._commands_socket.recv_multipart()
            except self._zmq.ZMQError as error:
                raise ViewError(
                    f"meshcat server at {self.zmq_url} did not answer {self._in_flight} "
                    f"command(s): {error}"
                ) from None
            self._in_flight -= 1
            if reply[-1] != b"ok":
                answer = reply[-1][:200].decode("utf-8", "replace")
                raise ViewError(f"meshcat server at {self.zmq_url} refused a command: {answer}")

    def set_object(self, path: str, obj: Any) -> None:
        """Create or replace the object at path."""
        self._send(self._commands.SetObject(obj, path=self._path(path)))

    def set_transform(self, path: str, matrix: np.ndarray) -> None:
        """Set the 4x4 pose of path relative to its parent."""
        self._send(self._commands.SetTransform(np.asarray(matrix, dtype=float), self._path(path)))

    def set_property(self, path: str, key: str, value: Any) -> None:
        """Set a three.js property (color, visible, position, ...) of path."""
        self._send(self._commands.SetProperty(key, value, self._path(path)))

    def delete(self, path: str) -> None:
        """Remove path and everything under it."""
        self._send(self._commands.Delete(self._path(path)))

    def wait_for_browser(self) -> None:
        """Block until a browser has connected (used by replay; the live run never waits)."""
        socket = self._window.zmq_socket
        socket.setsockopt(self._zmq.RCVTIMEO, -1)
        try:
            self._vis.wait()
        finally:
            socket.setsockopt(self._zmq.RCVTIMEO, SOCKET_TIMEOUT_MS)

    def close(self) -> None:
        """Close the socket and stop the server process this sink started."""
        with contextlib.suppress(Exception):
            self._commands_socket.close(linger=0)
        with contextlib.suppress(Exception):
            self._window.zmq_socket.close(linger=0)
        self._stop_server()

    def _stop_server(self) -> None:
        proc = self._server
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=2)
            except Exception:
                proc.kill()
                proc.wait()
        if proc is not None and proc.stdout is not None:
            with contextlib.suppress(Exception):
                proc.stdout.close()


class RecordingSink:
    """A Sink that keeps the scene in memory: for tests, benchmarks and headless runs.

    `commands` lists every (op, path, value); `objects`, `transforms` and `properties` hold the
    scene as a browser would show it. `delay_s` makes each command take that long, like a slow
    meshcat server.
    """

    url = "memory://arborist-view"

    def __init__(self, delay_s: float = 0.0, keep_commands: bool = True):
        self.delay_s = delay_s
        self.keep_commands = keep_commands
        self.commands: list[tuple[str, str, Any]] = []
        self.count = 0
        self.objects: dict[str, Any] = {}
        self.transforms: dict[str, np.ndarray] = {}
        self.properties: dict[tuple[str, str], Any] = {}
        self.closed = False

    def _record(self, op: str, path: str, value: Any) -> None:
        if self.delay_s:
            import time

            time.sleep(self.delay_s)
        self.count += 1
        if self.keep_commands:
            self.commands.append((op, path, value))

    def set_object(self, path: str, obj: Any) -> None:
        """Store the object at path (its old properties are dropped, as meshcat does)."""
        self._record("set_object", path, obj)
        self.objects[path] = obj
        for key in [k for k in self.properties if k[0] == path]:
            del self.properties[key]

    def set_transform(self, path: str, matrix: np.ndarray) -> None:
        """Store the pose of path."""
        self._record("set_transform", path, matrix)
        self.transforms[path] = np.array(matrix, dtype=float)

    def set_property(self, path: str, key: str, value: Any) -> None:
        """Store a property of path."""
        self._record("set_property", path, value)
        self.properties[(path, key)] = value

    def delete(self, path: str) -> None:
        """Forget path and everything under it."""
        self._record("delete", path, None)
        prefix = path.rstrip("/") + "/"
        for store in (self.objects, self.transforms):
            for key in [k for k in store if k == path or k.startswith(prefix)]:
                del store[key]
        for key in [k for k in self.properties if k[0] == path or k[0].startswith(prefix)]:
            del self.properties[key]

    def world_pose(self, path: str) -> np.ndarray:
        """The pose of path in the scene root, composing the transforms of its ancestors."""
        parts = [p for p in path.split("/") if p]
        pose = np.eye(4)
        for i in range(1, len(parts) + 1):
            key = "/" + "/".join(parts[:i])
            if key in self.transforms:
                pose = pose @ self.transforms[key]
        return pose

    def close(self) -> None:
        """Mark the sink closed."""
        self.closed = True
