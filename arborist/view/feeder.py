"""The feeder: a helper process that owns the meshcat connection, so the run's GIL stays free.

meshcat-python needs one ZeroMQ round trip per command. Made from the publisher thread, each
round trip releases and re-takes the interpreter lock, and a busy control loop then makes the
thread wait up to the switch interval (5 ms) every time: the view starves and the loop pays for
the hand-overs. So the publisher thread only gathers one frame's commands into a list and hands
the whole frame to this process in one pipe write; the process makes the round trips.

Protocol (parent -> child on stdin): 4-byte big-endian length, then a pickled tuple:
("frame", [(op, path, value), ...]), ("wait",) or ("close",). Child -> parent on stdout, one line
each: "url WEB_URL ZMQ_URL SERVER_PID" once started, "ack" after each frame, "ok" after a wait, and
"error MESSAGE" before exiting on a failure. Only arborist's own processes speak it.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import time
from typing import IO, Any

from arborist.view.backend import MeshcatSink, ViewError

START_TIMEOUT_S = 20.0
REPLY_TIMEOUT_S = 10.0
_HEADER = struct.Struct(">I")


def _read_exactly(stream: IO[bytes], n: int) -> bytes | None:
    data = b""
    while len(data) < n:
        chunk = stream.read(n - len(data))
        if not chunk:
            return None
        data += chunk
    return data


def serve(zmq_url: str | None, stdin: IO[bytes], stdout: IO[str]) -> int:
    """The child's loop: start meshcat, then apply frames until told to close or stdin ends."""
    try:
        sink = MeshcatSink(zmq_url)
    except ViewError as error:
        print(f"error {error}", file=stdout, flush=True)
        return 1
    print(f"url {sink.url} {sink.zmq_url} {sink.server_pid}", file=stdout, flush=True)
    try:
        while True:
            header = _read_exactly(stdin, _HEADER.size)
            if header is None:
                return 0
            body = _read_exactly(stdin, _HEADER.unpack(header)[0])
            if body is None:
                return 0
            message = pickle.loads(body)
            kind = message[0]
            if kind == "frame":
                for op, path, value in message[1]:
                    if op == "set_property":
                        sink.set_property(path, value[0], value[1])
                    else:
                        getattr(sink, op)(path, *(() if value is None else (value,)))
                print("ack", file=stdout, flush=True)
            elif kind == "wait":
                sink.wait_for_browser()
                print("ok", file=stdout, flush=True)
            elif kind == "close":
                return 0
    except Exception as error:
        one_line = " ".join(f"{type(error).__name__}: {error}".split())
        with contextlib.suppress(Exception):
            print(f"error {one_line}", file=stdout, flush=True)
        return 1
    finally:
        sink.close()


MAX_IN_FLIGHT = 3


class FeederSink:
    """A Sink whose commands go, one frame per pipe write, to a feeder process and on to meshcat.

    Commands are buffered until end_frame(). At most MAX_IN_FLIGHT frames are unacknowledged:
    when the feeder falls behind, end_frame() waits, and the publisher coalesces meanwhile. Acks
    are only read then, so a frame normally costs the publisher thread a single pipe write.
    """

    def __init__(self, zmq_url: str | None = None):
        args = [sys.executable, "-m", "arborist.view.feeder"]
        if zmq_url:
            args += ["--zmq-url", zmq_url]
        self._proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self._frame: list[tuple[str, str, Any]] = []
        self._in_flight = 0
        self._buffer = b""
        line = self._reply(START_TIMEOUT_S)
        if not line.startswith("url "):
            self._kill()
            raise ViewError(f"the live view could not start: {line.removeprefix('error ')}")
        _, self.url, self.zmq_url, pid = line.split(" ", 3)
        self._server_pid = int(pid) if pid.isdigit() else None

    # ---- the Sink interface: buffer --------------------------------------------------
    def set_object(self, path: str, obj: Any) -> None:
        """Queue: create or replace the object at path."""
        self._frame.append(("set_object", path, obj))

    def set_transform(self, path: str, matrix: Any) -> None:
        """Queue: set the pose of path."""
        self._frame.append(("set_transform", path, matrix))

    def set_property(self, path: str, key: str, value: Any) -> None:
        """Queue: set a property of path."""
        self._frame.append(("set_property", path, (key, value)))

    def delete(self, path: str) -> None:
        """Queue: remove path and its children."""
        self._frame.append(("delete", path, None))

    def end_frame(self) -> None:
        """Send the queued commands as one frame (after the previous frame was acknowledged)."""
        if not self._frame:
            return
        while self._in_flight >= MAX_IN_FLIGHT:
            self._expect("ack")
            self._in_flight -= 1
        frame, self._frame = self._frame, []
        self._send(("frame", frame))
        self._in_flight += 1

    def _drain(self) -> None:
        """Wait for every frame sent so far to be acknowledged."""
        while self._in_flight:
            self._expect("ack")
            self._in_flight -= 1

    # ---- control ---------------------------------------------------------------------
    def wait_for_browser(self) -> None:
        """Block until a browser has connected to the meshcat server."""
        self.end_frame()
        self._drain()
        self._send(("wait",))
        self._expect("ok", timeout_s=None)

    def close(self) -> None:
        """Deliver the last frame, then stop the feeder and its meshcat server."""
        if self._proc.poll() is None:
            with contextlib.suppress(ViewError, OSError):
                self.end_frame()
                self._drain()
                self._send(("close",))
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._kill()
        self._stop_orphaned_server()
        for stream in (self._proc.stdin, self._proc.stdout):
            with contextlib.suppress(Exception):
                stream.close()  # type: ignore[union-attr]

    def _stop_orphaned_server(self) -> None:
        """A feeder that was killed could not stop its meshcat server: stop it here."""
        pid = self._server_pid
        if pid is None:
            return
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as cmdline:
                if b"meshcat.servers.zmqserver" not in cmdline.read():
                    return
            os.kill(pid, signal.SIGTERM)
        except (OSError, ValueError):
            return  # already gone (or no /proc: then the server ends with its session)

    # ---- plumbing --------------------------------------------------------------------
    def _send(self, message: tuple) -> None:
        body = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        try:
            self._proc.stdin.write(_HEADER.pack(len(body)) + body)  # type: ignore[union-attr]
            self._proc.stdin.flush()  # type: ignore[union-attr]
        except (BrokenPipeError, OSError):
            raise ViewError(f"the live view's feeder stopped: {self._last_words()}") from None

    def _expect(self, word: str, timeout_s: float | None = REPLY_TIMEOUT_S) -> None:
        line = self._reply(timeout_s)
        if line != word:
            raise ViewError(f"the live view's feeder stopped: {line.removeprefix('error ')}")

    def _reply(self, timeout_s: float | None) -> str:
        """One line from the feeder; 'error ...' when it ends or does not answer in time."""
        stdout = self._proc.stdout
        assert stdout is not None
        fd = stdout.fileno()
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while b"\n" not in self._buffer:
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                return f"error no answer from the feeder within {timeout_s} s"
            chunk = os.read(fd, 65536)
            if not chunk:
                return f"error feeder exited with status {self._proc.wait()}"
            self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        return line.decode("utf-8", "replace").strip()

    def _last_words(self) -> str:
        line = self._reply(1.0)
        return line.removeprefix("error ")

    def _kill(self) -> None:
        self._proc.kill()
        self._proc.wait()


def main(argv: list[str] | None = None) -> int:
    """Entry point of the feeder process (`python -m arborist.view.feeder`)."""
    parser = argparse.ArgumentParser(description="arborist live view feeder (internal)")
    parser.add_argument("--zmq-url", default=None)
    args = parser.parse_args(argv)
    return serve(args.zmq_url, sys.stdin.buffer, sys.stdout)


if __name__ == "__main__":
    sys.exit(main())
