"""How a robot's exchanges are scheduled: in lockstep with simulated time, or by a poller thread.

`LockstepLink` (the simulator's default) runs every exchange in the caller's thread; time moves
only in `sleep`, which steps the firmware a few ms at a time with a status poll after each step,
so the watchdog stays fed and telemetry has samples. `ThreadedLink` (the real board, or the
simulator paced to the wall clock) owns the transport in a background thread that exchanges
continuously at `rate_hz`: the pending setpoint first (a slot of depth 1: the latest wins), then
queued commands, else a status poll. Callers never wait on it except for a command's reply.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable
from typing import Protocol

from arborist.drivers.errors import DeviceDisconnected, DeviceError, DeviceTimeout

StateCallback = Callable[[float, bytes], None]
"""Called with (robot time in s, reply report) after every exchange that returns joint state."""


class Transport(Protocol):
    """Anything that exchanges one report for one reply."""

    def exchange(self, report: bytes) -> bytes: ...

    def close(self) -> None: ...


class LockstepLink:
    """Exchanges in the caller's thread; robot time is the simulated firmware's clock."""

    def __init__(self, transport, poll_report: bytes, on_state: StateCallback, poll_ms: int = 5):
        if poll_ms < 1:
            raise ValueError(f"poll_ms must be >= 1, got {poll_ms}")
        self.transport = transport
        self.poll_report = poll_report
        self.on_state = on_state
        self.poll_ms = int(poll_ms)
        self.exchanges = 0
        self._owed_s = 0.0

    def now(self) -> float:
        """Simulated time, s."""
        return self.transport.time_s

    def request(self, report: bytes, *, state: bool = False, extra_s: float = 0.0) -> bytes:
        """One exchange now; `state` passes the reply to the state callback as well (`extra_s`,
        the extra time a slow request may take, does not apply to simulated time)."""
        reply = self.transport.exchange(report)
        self.exchanges += 1
        if state:
            self.on_state(self.now(), reply)
        return reply

    def send_setpoint(self, report: bytes) -> None:
        """Send a setpoint at once (simulated time does not move)."""
        self.request(report, state=True)

    def poll(self) -> None:
        """A status exchange at the present time."""
        self.request(self.poll_report, state=True)

    def sleep(self, seconds: float) -> None:
        """Advance simulated time by `seconds`, polling every poll_ms.

        The firmware runs in whole milliseconds; the sub-millisecond rest is carried over to the
        next sleep, so many short sleeps add up to the time asked for.
        """
        self._owed_s += seconds
        remaining = math.floor(self._owed_s * 1000.0 + 1e-9)
        self._owed_s -= remaining / 1000.0
        while remaining > 0:
            step = min(self.poll_ms, remaining)
            self.transport.step(step)
            remaining -= step
            self.poll()

    def go_silent(self, seconds: float) -> None:
        """Let `seconds` of simulated time pass with no report from the host (watchdog tests)."""
        self.transport.step(round(seconds * 1000.0))

    def raise_pending(self) -> None:
        """Lockstep errors surface where they happen; nothing is ever pending."""

    def close(self) -> None:
        """Close the transport."""
        self.transport.close()


class _Pending:
    __slots__ = ("done", "error", "extra_s", "reply", "report", "state")

    def __init__(self, report: bytes, state: bool, extra_s: float = 0.0):
        self.report = report
        self.state = state
        self.extra_s = extra_s
        self.done = threading.Event()
        self.reply: bytes | None = None
        self.error: BaseException | None = None


class ThreadedLink:
    """A background thread owning the transport and exchanging at `rate_hz` (wall clock).

    A device fault in the thread (unplug, a persistent timeout, a rejected setpoint, a decode
    error) is kept and raised by the caller's next call; unplugs and timeouts longer than
    `timeout_s` end the thread. Robot time is the wall clock since the link opened.
    """

    def __init__(
        self,
        transport,
        poll_report: bytes,
        on_state: StateCallback,
        *,
        rate_hz: float = 500.0,
        timeout_s: float = 0.5,
        clock: Callable[[], float] = time.monotonic,
    ):
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        self.transport = transport
        self.poll_report = poll_report
        self.on_state = on_state
        self.period_s = 1.0 / rate_hz
        self.timeout_s = timeout_s
        self._clock = clock
        self._t0 = clock()
        self._lock = threading.Lock()
        self._setpoint: bytes | None = None
        self._commands: queue.SimpleQueue[_Pending] = queue.SimpleQueue()
        self._stop = threading.Event()
        self._dead = threading.Event()
        self._fatal: DeviceError | None = None
        self._pending_error: DeviceError | None = None
        self._first_state = threading.Event()
        self._quiet_until = 0.0
        self.exchanges = 0
        self._thread = threading.Thread(target=self._run, name="arborist-poller", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ caller side
    def now(self) -> float:
        """Wall-clock time since the link opened, s."""
        return self._clock() - self._t0

    def wait_first_state(self) -> None:
        """Block until the first state reply arrived (or raise the fault that prevented it)."""
        deadline = time.monotonic() + self.timeout_s
        while not self._first_state.wait(0.01):
            self.raise_pending()
            if time.monotonic() > deadline:
                raise DeviceTimeout(f"no status from the device within {self.timeout_s} s")
        self.raise_pending()

    def request(self, report: bytes, *, state: bool = False, extra_s: float = 0.0) -> bytes:
        """Have the thread exchange `report` next and wait for its reply (DeviceTimeout if none);
        `extra_s` is how much longer than the timeout a slow request (a flash write) may take."""
        self.raise_pending()
        pending = _Pending(report, state, extra_s)
        self._commands.put(pending)
        if not pending.done.wait(self.timeout_s + extra_s + 4 * self.period_s):
            self.raise_pending()
            raise DeviceTimeout(f"no reply from the device within {self.timeout_s} s")
        if pending.error is not None:
            raise pending.error
        assert pending.reply is not None
        return pending.reply

    def send_setpoint(self, report: bytes) -> None:
        """Leave `report` for the thread's next exchange (replacing any unsent one); never waits."""
        self.raise_pending()
        with self._lock:
            self._setpoint = report

    def poll(self) -> None:
        """Nothing to do: the thread polls continuously; raise any fault it met."""
        self.raise_pending()

    def sleep(self, seconds: float) -> None:
        """Wait `seconds` of wall time (raising early if the device fails meanwhile)."""
        self.raise_pending()
        if seconds > 0:
            self._dead.wait(seconds)
        self.raise_pending()

    def go_silent(self, seconds: float) -> None:
        """Stop exchanging for `seconds` of wall time (the board then sees a silent host)."""
        self.raise_pending()
        with self._lock:
            self._quiet_until = time.monotonic() + seconds
        time.sleep(seconds)
        self.raise_pending()

    def raise_pending(self) -> None:
        """Raise the fault the thread met, once for a transient one, always for a fatal one."""
        with self._lock:
            error, self._pending_error = self._pending_error, None
        if error is not None:
            raise error
        if self._fatal is not None:
            raise self._fatal

    def close(self) -> None:
        """Stop the thread and close the transport (idempotent)."""
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=max(1.0, 2 * self.timeout_s))
        self.transport.close()

    # ------------------------------------------------------------------ thread side
    def _run(self) -> None:
        next_s = time.monotonic()
        timing_out_since: float | None = None
        while not self._stop.is_set():
            pending: _Pending | None = None
            quiet_s = self._quiet_until - time.monotonic()
            if quiet_s > 0:
                self._stop.wait(quiet_s)
                next_s = time.monotonic()
                continue
            try:
                with self._lock:
                    setpoint, self._setpoint = self._setpoint, None
                if setpoint is not None:
                    self._exchange_state(setpoint)
                else:
                    try:
                        pending = self._commands.get_nowait()
                    except queue.Empty:
                        self._exchange_state(self.poll_report)
                    else:
                        reply = self._exchange_slow(pending)
                        self.exchanges += 1
                        if pending.state:
                            self.on_state(self.now(), reply)
                        pending.reply = reply
                        pending.done.set()
                timing_out_since = None
            except DeviceTimeout as error:
                if pending is not None:
                    pending.error = error
                    pending.done.set()
                now = time.monotonic()
                timing_out_since = timing_out_since or now
                if now - timing_out_since >= self.timeout_s:
                    self._die(error)
                    return
            except DeviceDisconnected as error:
                if pending is not None:
                    pending.error = error
                    pending.done.set()
                self._die(error)
                return
            except DeviceError as error:
                if pending is not None:
                    pending.error = error
                    pending.done.set()
                else:
                    with self._lock:
                        self._pending_error = error
            except Exception as error:  # a bug or a disk error in the state callback
                wrapped = DeviceDisconnected(f"the poller thread failed: {error!r}")
                wrapped.__cause__ = error
                if pending is not None:
                    pending.error = wrapped
                    pending.done.set()
                self._die(wrapped)
                return
            next_s += self.period_s
            delay = next_s - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            elif delay < -self.period_s:
                next_s = time.monotonic()  # fell behind: do not burst to catch up
        self._dead.set()

    def _exchange_slow(self, pending: _Pending) -> bytes:
        """Exchange a queued command, giving the transport `extra_s` more time if it takes it."""
        if pending.extra_s > 0 and hasattr(self.transport, "exchange_slow"):
            return self.transport.exchange_slow(pending.report, pending.extra_s)
        return self.transport.exchange(pending.report)

    def _exchange_state(self, report: bytes) -> None:
        reply = self.transport.exchange(report)
        self.exchanges += 1
        self.on_state(self.now(), reply)
        self._first_state.set()

    def _die(self, error: DeviceError) -> None:
        self._fatal = error
        self._dead.set()
        while True:
            try:
                pending = self._commands.get_nowait()
            except queue.Empty:
                return
            pending.error = error
            pending.done.set()
