"""Host overhead per exchange (encode, transport, decode), target <= 20 µs through the simulator.

USB full-speed HID carries one 64-byte report per 1 ms frame each way: about 500 round trips/s,
i.e. a 2000 µs budget per exchange. The host's share must stay a small fraction of that.

    python bench/bench_drivers.py [--n 20000] [--short]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from arborist.drivers.codec import CODEC
from arborist.drivers.device import DeviceRobot
from arborist.drivers.link import LockstepLink
from arborist.robot import RobotDescription

TARGET_US = 20.0
USB_ROUND_TRIPS_PER_S = 500.0


class EchoTransport:
    """Answers every request instantly with a canned state reply: measures the host alone."""

    def __init__(self):
        fields = {f.name: 1.0 for f in CODEC.spec.servers["status"].reply}
        bits = CODEC.spec.flags
        fields["flags"] = float(1 << bits["calibrated"] | 1 << bits["enabled"])
        self.status = CODEC.encode_reply("status", fields)
        self.setpoint = CODEC.encode_reply("setpoint", fields)
        self.config = None
        self.time_s = 0.0
        self.setpoint_id = CODEC.encode_request("setpoint", partial=True)[:4]
        self.config_id = CODEC.encode_request("pid_config", partial=True)[:4]

    def exchange(self, report: bytes) -> bytes:
        head = report[:4]
        if head == self.config_id:
            return CODEC.encode_reply("pid_config", CODEC.decode_request(report).fields)
        return self.setpoint if head == self.setpoint_id else self.status

    def step(self, ms: int) -> None:
        self.time_s += ms / 1000.0

    def close(self) -> None:
        pass


def per_call_us(fn, n: int) -> float:
    """Best of 5 runs of n calls, µs per call."""
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - start) / n)
    return best * 1e6


def report(name: str, us: float) -> None:
    headroom = 1e6 / USB_ROUND_TRIPS_PER_S / us
    verdict = "ok" if us <= TARGET_US else "OVER TARGET"
    print(f"{name:<44} {us:7.2f} µs  ({headroom:6.0f}x headroom vs USB HID)  {verdict}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=20000, help="calls per measurement")
    parser.add_argument("--short", action="store_true", help="a smoke run of a few seconds")
    args = parser.parse_args()
    n = 1000 if args.short else args.n
    description = RobotDescription.default()
    print(
        f"target <= {TARGET_US} µs per exchange; USB HID ~{USB_ROUND_TRIPS_PER_S:.0f} round "
        f"trips/s = {1e6 / USB_ROUND_TRIPS_PER_S:.0f} µs each\n"
    )

    echo = EchoTransport()
    robot = DeviceRobot(
        "sim", description, lambda poll, cb: LockstepLink(echo, poll, cb), plant=None
    )
    q = np.array([0.1, 0.5, 0.2])
    report("host only: status() (encode, decode, Status)", per_call_us(robot.status, n))
    report(
        "host only: move_joints() (check, encode, decode)",
        per_call_us(lambda: robot.move_joints(q), n),
    )

    try:
        from arborist.drivers.homing import connect_homed

        sim = connect_homed("sim")
    except Exception as error:  # the extension is optional for this benchmark
        print(f"\nsimulator not available ({error}); skipped the through-the-sim figures")
        return
    firmware = sim.plant._firmware
    poll = CODEC.encode_request("status")
    firmware_us = per_call_us(lambda: firmware.exchange(poll), n)
    total_us = per_call_us(sim.status, n)
    print(f"\n{'firmware core alone: Firmware.exchange()':<44} {firmware_us:7.2f} µs")
    print(f"{'through the sim: status() total':<44} {total_us:7.2f} µs")
    report("through the sim: host overhead (total - core)", total_us - firmware_us)
    sim.move_joints(q)
    start = time.perf_counter()
    sim.sleep(10.0)
    wall = time.perf_counter() - start
    print(
        f"\nlockstep sleep(10 s) took {wall:.2f} s wall: {10.0 / wall:.0f}x real time "
        f"(1 kHz firmware, a status poll every 5 ms)"
    )
    sim.close()
    background_polling(q, 0.3 if args.short else 2.0)


def background_polling(q, seconds: float = 2.0) -> None:
    """The poller thread of the real board's link (here on the wall-clock sim): its exchange
    rate while the caller is busy reading status and sending setpoints (target >= 200 Hz)."""
    from arborist.drivers.homing import connect_homed

    with connect_homed("sim", realtime=True) as robot:
        link = robot.link
        calls = 0
        start_exchanges = link.exchanges
        start = time.perf_counter()
        while time.perf_counter() - start < seconds:
            robot.status()
            robot.move_joints(q)
            calls += 1
        elapsed = time.perf_counter() - start
        rate = (link.exchanges - start_exchanges) / elapsed
    verdict = "ok" if rate >= 200 else "MISSED"
    print(
        f"\npoller thread (wall-clock link, as on the board): {rate:.0f} exchanges/s while the "
        f"caller made {calls / elapsed:.0f} status()+move_joints() calls/s "
        f"(target >= 200 Hz)  {verdict}"
    )


if __name__ == "__main__":
    main()
