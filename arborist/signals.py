"""Signals for a command: SIGINT, SIGTERM and SIGHUP end a run cleanly, with its report.

`install()` (the `arborist` command calls it first thing) makes the first of these signals raise
in the main thread: `Interrupted` (a KeyboardInterrupt) for SIGINT, `Terminated` for SIGTERM and
SIGHUP. The run catches it, stops the arm and writes its report; later signals are only
recorded, so a second Ctrl-C cannot cut the shut-down short. Inside `deferred()` (the shut-down
itself) even the first one is only recorded, and `received()` tells the caller afterwards.

An exception raised from a signal handler can land anywhere, and library code may swallow it
or turn it into another (numpy turns it into an ImportError when it lands in numpy's import).
So the record is what counts: `check()` raises again at the run's safe points (after loading,
after validation, after start-up, before every tick) whenever a signal was received, and
`is_signal(error)` is true for any error once a signal came. Before one came, it tells a
plugin's own `KeyboardInterrupt` (that plugin's error like any other) from Ctrl-C.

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
    raise exception_for(signum)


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
    global _installed, _received, _raised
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
        _installed, _received, _raised = False, None, False


def installed() -> bool:
    """Whether install() ran in this process."""
    return _installed


def received() -> int | None:
    """The first signal received since install(), or None."""
    return _received


def is_signal(error: BaseException) -> bool:
    """Whether `error` stands for a signal to this process (not a plugin's own exception): a
    handled signal's exception, or any error once a signal was received (it may have been
    swallowed or converted on its way). Without install() (a library caller), a
    KeyboardInterrupt is taken for Ctrl-C."""
    if isinstance(error, Interrupted | Terminated) or _received is not None:
        return True
    return isinstance(error, KeyboardInterrupt) and not _installed


def signal_of(error: BaseException) -> int:
    """The signal number an interrupt stands for: the one received, else the error's own
    (SIGINT for a plain KeyboardInterrupt)."""
    return _received if _received is not None else getattr(error, "signum", signal.SIGINT)


def exception_for(signum: int) -> BaseException:
    """The exception that stands for a signal: Interrupted or Terminated."""
    return Interrupted(signum) if signum == signal.SIGINT else Terminated(signum)


def check() -> None:
    """Raise the received signal's exception, if one was received (a safe point of the run)."""
    if _received is not None and not _deferring:
        raise exception_for(_received)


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
