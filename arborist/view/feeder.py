"""The feeder: a helper process that owns the scene and the meshcat connection.

Everything that costs interpreter time per frame runs here, not in the run's process: the
`Scene`'s diffing (forward kinematics, transforms, tree recolouring, object poses), the label
images and meshcat's ZeroMQ round trips. The run's process only copies the newest raw state of
each kind (q and gripper opening, node statuses, objects, layout, camera, detections,
trajectory) into shared memory, from the publishing thread itself: no thread of its own asks for
the interpreter lock, and no system call hands it over. (A background thread in the run's
process that wakes each frame is starved and costly: the simulator releases the lock every step,
which resets the waiter's switch timer, so it waits tens of ms per frame while the loop pays a
futex wake per step; see docs/live-view.md.)

Shared state (`StateBoard`, a file in /dev/shm mapped by both and unlinked once both mapped
it): a header (u64 frames applied at 0, u64 meshcat commands at 8, written by the feeder), then
one slot per kind of state (STATE_KINDS): u64 seq, u64 applied seq, u64 length, u64 CRC-32,
then the pickled value. The writer (the run's process, one thread at a time) makes seq odd,
writes the value, its length and checksum, then makes seq even; the feeder copies a slot whose
seq is even and unchanged across the copy and whose checksum matches (a seqlock; the CRC also
catches a torn copy where the memory model reorders loads), applies every changed kind in one
frame, at most `rate_hz` frames a second, then stores the applied seqs. Latest wins per kind.

Control (parent -> child on stdin): 4-byte big-endian length, then a pickled tuple:
("setup", board_path, description, meshes, rate_hz), ("wait",) or ("close",). Child -> parent
on stdout, one line each: "url WEB_URL ZMQ_URL SERVER_PID" once meshcat started, "ready" once
the scene is built, "ok" after a wait, and "error MESSAGE" before exiting on a failure. Only
arborist's own processes speak it.
"""

from __future__ import annotations

import argparse
import contextlib
import mmap
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
import zlib
from collections.abc import Mapping
from typing import IO, Any

from arborist.robot import RobotDescription
from arborist.view.arm_model import LinkMesh
from arborist.view.backend import MeshcatSink, ViewError
from arborist.view.lifetime import PARENT_ARG, die_with_parent
from arborist.view.world_state import STATE_KINDS

START_TIMEOUT_S = 20.0
REPLY_TIMEOUT_S = 10.0
#: how often the feeder looks for new state (s): well under a 60 Hz frame period
POLL_S = 0.002
#: the feeder's (and its meshcat server's) niceness once the scene is built: the run (nice 0)
#: gets about nine tenths of a core it shares with them. At 19 they got 1.5 % of a core beside
#: two busy nice-0 neighbours, and a 0.1 s frame took 7 s to draw; at 10 it takes about 1 s.
NICE = 10
#: after this long without new state (s), the feeder looks only every QUIET_POLL_S
QUIET_S = 0.5
QUIET_POLL_S = 0.02
#: how often the run's process checks that the feeder lives (s), at most
CHECK_S = 0.5
_KIB = 1024
#: bytes reserved for each kind's pickled value (the file is sparse: unused bytes cost nothing)
SLOT_BYTES = {
    "table": 64 * _KIB,
    "layout": 4096 * _KIB,
    "robot": 64 * _KIB,
    "statuses": 2048 * _KIB,
    "bins": 1024 * _KIB,
    "objects": 2048 * _KIB,
    "camera": 64 * _KIB,
    "detections": 1024 * _KIB,
    "trajectory": 16384 * _KIB,
}
_HEADER = struct.Struct(">I")
_SLOT_HEADER = 32
_U64 = struct.Struct("<Q")


class StateBoard:
    """The newest raw state of each kind, in shared memory: the run writes, the feeder reads."""

    def __init__(self, memory: mmap.mmap):
        self._mm = memory
        self._at: dict[str, int] = {}
        offset = 64
        for kind in STATE_KINDS:
            self._at[kind] = offset
            offset += _SLOT_HEADER + SLOT_BYTES[kind]
        self._seen = {kind: 0 for kind in STATE_KINDS}  # reader: seqs applied

    @staticmethod
    def size_bytes() -> int:
        """Bytes the board needs."""
        return 64 + sum(_SLOT_HEADER + SLOT_BYTES[k] for k in STATE_KINDS)

    @classmethod
    def create(cls) -> tuple[StateBoard, str]:
        """A new, empty board in a file (in /dev/shm if there is one); returns it and its path."""
        where = "/dev/shm" if os.path.isdir("/dev/shm") else None
        fd, path = tempfile.mkstemp(prefix="arborist-view-", dir=where)
        try:
            os.ftruncate(fd, cls.size_bytes())
            memory = mmap.mmap(fd, cls.size_bytes())
        except OSError:
            os.close(fd)
            os.unlink(path)
            raise
        os.close(fd)
        return cls(memory), path

    @classmethod
    def attach(cls, path: str) -> StateBoard:
        """The board another process created at path."""
        with open(path, "r+b") as file:
            return cls(mmap.mmap(file.fileno(), cls.size_bytes()))

    # ---- writer: the run's process -------------------------------------------------------
    def write(self, kind: str, data: bytes) -> bool:
        """Store the newest value of a kind; True if the previous one was never applied."""
        at = self._at[kind]
        if len(data) > SLOT_BYTES[kind]:
            raise ViewError(
                f"live view {kind!r} state of {len(data)} bytes exceeds its {SLOT_BYTES[kind]} "
                "byte slot"
            )
        mm = self._mm
        (seq,) = _U64.unpack_from(mm, at)
        (applied,) = _U64.unpack_from(mm, at + 8)
        _U64.pack_into(mm, at, seq + 1)  # odd: being written
        mm[at + _SLOT_HEADER : at + _SLOT_HEADER + len(data)] = data
        _U64.pack_into(mm, at + 16, len(data))
        _U64.pack_into(mm, at + 24, zlib.crc32(data))
        _U64.pack_into(mm, at, seq + 2)
        return applied != seq

    def all_applied(self) -> bool:
        """True when the feeder applied the newest value of every kind."""
        mm = self._mm
        return all(
            _U64.unpack_from(mm, at)[0] == _U64.unpack_from(mm, at + 8)[0]
            for at in self._at.values()
        )

    @property
    def frames(self) -> int:
        """Frames the feeder applied so far."""
        return _U64.unpack_from(self._mm, 0)[0]

    @property
    def messages(self) -> int:
        """Meshcat commands the feeder sent so far."""
        return _U64.unpack_from(self._mm, 8)[0]

    # ---- reader: the feeder --------------------------------------------------------------
    def read_changed(self) -> dict[str, tuple[int, bytes]]:
        """(seq, pickled value) of each kind written since it was last marked applied."""
        mm = self._mm
        changed = {}
        for kind, at in self._at.items():
            (seq,) = _U64.unpack_from(mm, at)
            if seq == self._seen[kind] or seq % 2:
                continue  # unchanged, or being written: next poll
            (length,) = _U64.unpack_from(mm, at + 16)
            (crc,) = _U64.unpack_from(mm, at + 24)
            if length > SLOT_BYTES[kind]:
                continue  # a torn header: next poll
            data = mm[at + _SLOT_HEADER : at + _SLOT_HEADER + length]
            # The sequence check is enough on x86-64's ordered stores; the checksum also catches
            # a torn copy where the memory model may reorder them (ARM): retried next poll.
            if _U64.unpack_from(mm, at)[0] == seq and zlib.crc32(data) == crc:
                changed[kind] = (seq, data)
        return changed

    def mark_applied(self, seqs: Mapping[str, int], frames: int, messages: int) -> None:
        """Record what was applied (so the writer's flush() knows), with the counters."""
        mm = self._mm
        _U64.pack_into(mm, 0, frames)
        _U64.pack_into(mm, 8, messages)
        for kind, seq in seqs.items():
            self._seen[kind] = seq
            _U64.pack_into(mm, self._at[kind] + 8, seq)

    def close(self) -> None:
        """Unmap the board."""
        with contextlib.suppress(Exception):
            self._mm.close()


class _Control:
    """Length-prefixed pickled messages from a file descriptor, with select() timeouts."""

    def __init__(self, fd: int):
        self._fd = fd
        self._buffer = b""

    def read(self, timeout_s: float | None) -> tuple | None:
        """The next message; () when none came within timeout_s; None when the pipe closed."""
        while True:
            if len(self._buffer) >= _HEADER.size:
                (n,) = _HEADER.unpack_from(self._buffer)
                if len(self._buffer) >= _HEADER.size + n:
                    body = self._buffer[_HEADER.size : _HEADER.size + n]
                    self._buffer = self._buffer[_HEADER.size + n :]
                    return pickle.loads(body)
            ready, _, _ = select.select([self._fd], [], [], timeout_s)
            if not ready:
                return ()
            chunk = os.read(self._fd, 65536)
            if not chunk:
                return None
            self._buffer += chunk


def serve(zmq_url: str | None, stdin: IO[bytes], stdout: IO[str]) -> int:
    """The child's loop: start meshcat, build the scene, apply new state until closed.

    Once the scene is built, the feeder and the meshcat server it started drop to a lower
    priority (NICE): on a busy machine the control loop keeps its core and the view draws fewer
    frames. Not before: at a low priority among busy neighbours, starting meshcat took minutes.
    """
    # The scene (meshcat's geometry, and with it IPython) is the child's alone: the run's
    # process that holds a FeederLink never imports it.
    from arborist.view.scene import Scene, apply_state

    try:
        sink = MeshcatSink(zmq_url)
    except ViewError as error:
        print(f"error {error}", file=stdout, flush=True)
        return 1
    print(f"url {sink.url} {sink.zmq_url} {sink.server_pid}", file=stdout, flush=True)
    control = _Control(stdin.fileno())
    board: StateBoard | None = None
    try:
        setup = control.read(START_TIMEOUT_S)
        if not setup or setup[0] != "setup":
            return 0 if setup is None else 1
        _, path, description, meshes, rate_hz = setup
        board = StateBoard.attach(path)
        scene = Scene(sink, description, meshes)
        scene.build()
        sink.end_frame()
        lower_priority(os.getpid(), sink.server_pid)
        print("ready", file=stdout, flush=True)
        period = 1.0 / rate_hz
        frames = 0
        statuses: Any = None
        next_frame = 0.0
        poll_s = POLL_S
        while True:
            now = time.monotonic()
            if now >= next_frame:
                changed = board.read_changed()
                if changed:
                    state = {kind: pickle.loads(data) for kind, (_, data) in changed.items()}
                    if "statuses" in state:
                        statuses = state["statuses"]
                    elif "layout" in state and statuses is not None:
                        state["statuses"] = statuses  # a new panel starts idle: recolour it
                    apply_state(scene, state)
                    sink.end_frame()
                    frames += 1
                    seqs = {kind: seq for kind, (seq, _) in changed.items()}
                    board.mark_applied(seqs, frames, scene.messages)
                    next_frame = now + period
                elif now - next_frame > QUIET_S:
                    poll_s = QUIET_POLL_S  # nothing new for a while: look less often
            if now < next_frame:
                poll_s = POLL_S
            message = control.read(max(poll_s, next_frame - time.monotonic()))
            if message is None or (message and message[0] == "close"):
                return 0
            if message and message[0] == "wait":
                sink.wait_for_browser()
                print("ok", file=stdout, flush=True)
    except Exception as error:
        one_line = " ".join(f"{type(error).__name__}: {error}".split())
        with contextlib.suppress(Exception):
            print(f"error {one_line}", file=stdout, flush=True)
        return 1
    finally:
        if board is not None:
            board.close()
        sink.close()


def lower_priority(*pids: int | None) -> None:
    """Raise these processes' niceness to NICE (anyone may lower their own processes' priority).

    Linux keeps a niceness per thread, so every thread that exists now is set (zmq's I/O
    threads among them); threads started later inherit it.
    """
    for pid in pids:
        if pid is None:
            continue
        try:
            threads = [int(tid) for tid in os.listdir(f"/proc/{pid}/task")]
        except OSError:
            threads = [pid]
        for tid in threads:
            with contextlib.suppress(OSError):
                now = os.getpriority(os.PRIO_PROCESS, tid)
                os.setpriority(os.PRIO_PROCESS, tid, max(NICE, now))


class StateEncoder:
    """Raw state of one kind -> board bytes, cheaply: it runs on the control loop's thread.

    Node ids and statuses go over as text (UUIDs and enums pickle slowly); the text of each id
    and status object is remembered by identity, as a tick hands over the same ones each time.
    Joint angles go over as a tuple of floats.
    """

    def __init__(self, max_cached: int = 4096):
        self._text: dict[int, tuple[Any, str]] = {}
        self._max_cached = max_cached

    def _as_text(self, obj: Any) -> str:
        hit = self._text.get(id(obj))
        if hit is not None and hit[0] is obj:
            return hit[1]
        text = str(getattr(obj, "value", obj))
        if len(self._text) >= self._max_cached:
            self._text.clear()
        self._text[id(obj)] = (obj, text)  # holds obj, so its id is not reused meanwhile
        return text

    def encode(self, kind: str, value: Any) -> bytes:
        """The pickled value of a kind, as the feeder's apply_state reads it."""
        if kind == "statuses":
            text = self._as_text
            value = {text(k): None if v is None else text(v) for k, v in value.items()}
        elif kind == "robot":
            q, opening = value
            value = (tuple(q.tolist()) if hasattr(q, "tolist") else tuple(q), opening)
        return pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)


def encode_state(kind: str, value: Any) -> bytes:
    """A kind's raw state as board bytes (see StateEncoder), without a cache."""
    return StateEncoder().encode(kind, value)


class FeederLink:
    """The run's side of the feeder: starts it (and its meshcat server) and hands it state.

    `publish(kind, value)` costs the caller one pickle and one memory copy, with no system call
    and no thread to wake, so the caller keeps the interpreter lock. The feeder draws at most
    `rate_hz` frames a second from the newest value of each kind.
    """

    def __init__(
        self,
        description: RobotDescription,
        meshes: Mapping[int, LinkMesh] | None = None,
        zmq_url: str | None = None,
        rate_hz: float = 60.0,
    ):
        args = [sys.executable, "-m", "arborist.view.feeder", PARENT_ARG, str(os.getpid())]
        if zmq_url:
            args += ["--zmq-url", zmq_url]
        self._proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self._buffer = b""
        self._check_lock = threading.Lock()
        self._behind_since: float | None = None
        self._frames_seen = 0
        self._board: StateBoard | None = None
        self._encoder = StateEncoder()
        line = self._reply(START_TIMEOUT_S)
        if not line.startswith("url "):
            self._kill()
            raise ViewError(f"the live view could not start: {line.removeprefix('error ')}")
        _, self.url, self.zmq_url, pid = line.split(" ", 3)
        self._server_pid = int(pid) if pid.isdigit() else None
        board, path = StateBoard.create()
        self._board = board
        try:
            self._command(("setup", path, description, dict(meshes or {}), float(rate_hz)))
            line = self._reply(START_TIMEOUT_S)
        except ViewError as error:
            line = f"error {error}"
        finally:
            os.unlink(path)  # both processes have it mapped now (or the feeder failed)
        if line != "ready":
            self.close()
            raise ViewError(f"the live view could not start: {line.removeprefix('error ')}")

    # ---- state -----------------------------------------------------------------------
    def publish(self, kind: str, value: Any) -> bool:
        """Store the newest value of a kind for the feeder; True if it replaced an unapplied one."""
        if self._board is None:
            raise ViewError("the live view's feeder is closed")
        return self._board.write(kind, self._encoder.encode(kind, value))

    def all_applied(self) -> bool:
        """True when the feeder drew the newest value of every kind."""
        return self._board is None or self._board.all_applied()

    @property
    def frames(self) -> int:
        """Frames the feeder applied so far."""
        return 0 if self._board is None else self._board.frames

    @property
    def messages(self) -> int:
        """Meshcat commands the feeder sent so far."""
        return 0 if self._board is None else self._board.messages

    def check(self) -> None:
        """Raise ViewError if the feeder exited, or drew nothing for too long with state waiting."""
        with self._check_lock:
            if self._proc.poll() is not None:
                raise ViewError(f"the live view's feeder stopped: {self._last_words()}")
            frames = self.frames
            if self.all_applied() or frames != self._frames_seen:  # drawn, or drawing
                self._behind_since = None
                self._frames_seen = frames
            elif self._behind_since is None:
                self._behind_since = time.monotonic()
            elif time.monotonic() - self._behind_since > REPLY_TIMEOUT_S:
                raise ViewError(f"the live view's feeder drew nothing for {REPLY_TIMEOUT_S} s")

    # ---- control ---------------------------------------------------------------------
    def wait_for_browser(self) -> None:
        """Block until a browser has connected to the meshcat server."""
        self._command(("wait",))
        line = self._reply(None)
        if line != "ok":
            raise ViewError(f"the live view's feeder stopped: {line.removeprefix('error ')}")

    def close(self) -> None:
        """Stop the feeder (once it drew the newest state) and its meshcat server."""
        if self._proc.poll() is None:
            deadline = time.monotonic() + REPLY_TIMEOUT_S
            while not self.all_applied() and self._proc.poll() is None:
                if time.monotonic() > deadline:
                    break
                time.sleep(POLL_S)
            with contextlib.suppress(ViewError, OSError):
                self._command(("close",))
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._kill()
        self._stop_orphaned_server()
        for stream in (self._proc.stdin, self._proc.stdout):
            with contextlib.suppress(Exception):
                stream.close()  # type: ignore[union-attr]
        if self._board is not None:
            self._board.close()
            self._board = None

    def _stop_orphaned_server(self) -> None:
        """A feeder that was killed could not stop its meshcat server: stop it here."""
        pid = self._server_pid
        if pid is None:
            return
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as cmdline:
                if b"arborist.view.meshcat_server" not in cmdline.read():
                    return
            os.kill(pid, signal.SIGTERM)
        except (OSError, ValueError):
            return  # already gone (or no /proc: then the server ends with its session)

    # ---- plumbing --------------------------------------------------------------------
    def _command(self, message: tuple) -> None:
        body = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        try:
            self._proc.stdin.write(_HEADER.pack(len(body)) + body)  # type: ignore[union-attr]
            self._proc.stdin.flush()  # type: ignore[union-attr]
        except (BrokenPipeError, OSError):
            raise ViewError(f"the live view's feeder stopped: {self._last_words()}") from None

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
    parser.add_argument(PARENT_ARG, type=int, default=None)
    args = parser.parse_args(argv)
    die_with_parent(args.parent_pid)  # no feeder, and so no meshcat server, outlives the run
    return serve(args.zmq_url, sys.stdin.buffer, sys.stdout)


if __name__ == "__main__":
    sys.exit(main())
