"""Benchmark of the firmware simulator extension (arborist._firmware).

Prints simulated seconds per wall second for firmware + plant (target >= 500x real time) and
status exchanges per second through the extension (target >= 100 000/s).
Usage: python bench/bench_firmware.py [--sim-seconds S] [--exchanges N]
"""

from __future__ import annotations

import argparse
import math
import struct
import time

from arborist._firmware import Firmware

SIM_TARGET_X = 500.0
EXCHANGE_TARGET_PER_S = 100_000.0


def realtime_factor(sim_seconds: float) -> float:
    """Simulated s per wall s while the arm tracks a moving setpoint, host talking every 10 ms."""
    fw = Firmware(seed=0)
    fw.set_payload(0.2)
    ticks_per_rad = 4096 / (2 * math.pi)
    start = time.perf_counter()
    steps = int(sim_seconds * 100)
    for k in range(steps):
        t = k * 0.01
        q = [0.5 * math.sin(t), 0.8 + 0.3 * math.sin(0.7 * t), 0.3 * math.cos(t)]
        slots = [0.0] * 15
        for j in range(3):
            slots[3 * j] = q[j] * ticks_per_rad
        fw.exchange(struct.pack("<I15f", 37, *slots))
        fw.step(10)
    return sim_seconds / (time.perf_counter() - start)


def exchanges_per_second(count: int) -> float:
    fw = Firmware(seed=0)
    request = struct.pack("<I15f", 36, *([0.0] * 15))
    exchange = fw.exchange
    start = time.perf_counter()
    for _ in range(count):
        exchange(request)
    return count / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-seconds", type=float, default=60.0)
    parser.add_argument("--exchanges", type=int, default=500_000)
    parser.add_argument("--short", action="store_true", help="a smoke run of a few seconds")
    args = parser.parse_args()
    if args.short:
        args.sim_seconds, args.exchanges = 2.0, 20_000
    factor = realtime_factor(args.sim_seconds)
    rate = exchanges_per_second(args.exchanges)
    print(f"firmware+plant: {factor:,.0f}x real time (target >= {SIM_TARGET_X:,.0f}x)")
    print(f"exchanges: {rate:,.0f}/s (target >= {EXCHANGE_TARGET_PER_S:,.0f}/s)")


if __name__ == "__main__":
    main()
