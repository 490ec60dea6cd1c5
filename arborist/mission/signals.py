"""Signals for a command: SIGINT, SIGTERM and SIGHUP end a run cleanly, with its report.

`install()` (the `arborist` command calls it first thing) makes the first of these signals raise
in the main thread: `Interrupted` (a KeyboardInterrupt) for SIGINT, `Terminated` for SIGTERM and
SIGHUP. The run catches it, stops the arm and writes its report; later signals are only
recorded, so a second Ctrl-C cannot cut the shut-down short. Inside `deferred()` (the shut-down
itself) even the first one is only recorded, and `received()` tells the caller afterwards.

`is_signal(error)` tells a real signal from a plugin's own `KeyboardInterrupt`, which is that
plugin's error like any other.

Exit codes: 128 + the signal number: 130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType

HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupted(KeyboardInterrupt):
    """SIGINT (Ctrl-C) arrived; `signum` is signal.SIGINT."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived (`timeout`, `kill`, a closed terminal); `signum` says which."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_installed = False
_received: int | None = None
_raised = False
_deferring = 0


def _handler(signum: int, frame: FrameType | None) -> None:
    global _received, _raised
    if _received is None:
        _received = signum
    if _deferring or _raised:
        return
    _raised = True
    raise Interrupted(signum) if signum == signal.SIGINT else Terminated(signum)


def install() -> None:
    """Handle SIGINT, SIGTERM and SIGHUP from now on (main thread only; else a no-op)."""
    global _installed, _received, _raised
    if threading.current_thread() is not threading.main_thread():
        return
    for signum in HANDLED:
        signal.signal(signum, _handler)
    _installed, _received, _raised = True, None, False


@contextlib.contextmanager
def handled() -> Iterator[None]:
    """install() for the block, then the previous handlers back (a command run in-process, as
    tests do, leaves the process as it found it)."""
    global _installed
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {signum: signal.getsignal(signum) for signum in HANDLED}
    install()
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        _installed = False


def installed() -> bool:
    """Whether install() ran in this process."""
    return _installed


def received() -> int | None:
    """The first signal received since install(), or None."""
    return _received


def is_signal(error: BaseException) -> bool:
    """Whether `error` stands for a signal to this process (not a plugin's own exception).

    Without install() (a library caller), any KeyboardInterrupt is taken for Ctrl-C.
    """
    if isinstance(error, Interrupted | Terminated):
        return True
    return isinstance(error, KeyboardInterrupt) and not _installed


def signal_of(error: BaseException) -> int:
    """The signal number an interrupt stands for (SIGINT for a plain KeyboardInterrupt)."""
    return getattr(error, "signum", signal.SIGINT)


def describe(signum: int) -> str:
    """'interrupted by SIGTERM' / '... (Ctrl-C)': the reason a report records."""
    name = signal.Signals(signum).name
    return f"interrupted by {name}" + (" (Ctrl-C)" if signum == signal.SIGINT else "")


def exit_code(signum: int) -> int:
    """The exit status for a run a signal ended: 128 + its number (130, 143, 129)."""
    return 128 + int(signum)


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Record, but do not raise, the handled signals inside the block (a shut-down that must
    complete: stopping the arm, closing recordings, writing the report)."""
    global _deferring
    _deferring += 1
    try:
        yield
    finally:
        _deferring -= 1
