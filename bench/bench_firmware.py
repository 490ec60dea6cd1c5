"""Benchmark of the firmware simulator extension (arborist._firmware) and the board build's size.

The simulator runs the firmware core on a chip-level board emulation (SPI encoder frames answered
one frame late, servo pulse widths into the servo/DC-motor plant, ADC counts, a flash page).
Prints, against the targets of issue #18 as the baseline:
- simulated seconds per wall second for a homed arm tracking a moving setpoint with the host
  talking every 10 ms (target >= 500x real time);
- status exchanges per second through the extension (target >= 100 000/s);
- the thumbv7em board build's flash and RAM (firmware/scripts/elf_size.py), when it is built.
The two rates are measured in interleaved rounds and the median is reported, both per wall second
and per CPU second of this process (on a shared, loaded machine the wall figure mostly measures
the other processes; the CPU figure is the simulator's own cost).

Usage: python bench/bench_firmware.py [--short] [--sim-seconds S] [--exchanges N] [--rounds R]
"""

from __future__ import annotations

import argparse
import math
import statistics
import struct
import subprocess
import sys
import time
from pathlib import Path

from arborist._firmware import Firmware

SIM_TARGET_X = 500.0
EXCHANGE_TARGET_PER_S = 100_000.0
ROOT = Path(__file__).resolve().parents[1]
BOARD_ELF = "thumbv7em-none-eabihf/release/arborist-nucleo"
TARGET_DIRS = (ROOT / "firmware" / "target", Path("/work/cargo-target"))
STATUS, CALIBRATION, SETPOINT = 36, 35, 37
ENABLE_SLOT = 9


def homed_firmware() -> Firmware:
    """A simulated arm homed at its power-up pose (relative calibration), as a host does it."""
    fw = Firmware(seed=0)
    fw.step(5)
    _, *slots = struct.unpack("<I15f", fw.exchange(struct.pack("<I15f", STATUS, *[0.0] * 15)))
    calibration = [slots[0], slots[3], slots[6]] + [0.0] * 12
    fw.exchange(struct.pack("<I15f", CALIBRATION, *calibration))
    return fw


def realtime_factor(sim_seconds: float) -> tuple[float, float]:
    """Simulated s per wall s and per CPU s while the arm tracks a moving setpoint, the host
    talking every 10 ms."""
    fw = homed_firmware()
    fw.set_payload(0.2)
    ticks_per_rad = 4096 / (2 * math.pi)
    steps = int(sim_seconds * 100)
    start, cpu = time.perf_counter(), time.process_time()
    for k in range(steps):
        t = k * 0.01
        q = [0.5 * math.sin(t), 0.8 + 0.3 * math.sin(0.7 * t), 0.3 * math.cos(t)]
        slots = [0.0] * 15
        for j in range(3):
            slots[3 * j] = q[j] * ticks_per_rad
        slots[ENABLE_SLOT] = 1.0
        fw.exchange(struct.pack("<I15f", SETPOINT, *slots))
        fw.step(10)
    return _rates(sim_seconds, start, cpu)


def _rates(amount: float, start: float, cpu: float) -> tuple[float, float]:
    """`amount` per wall second and per CPU second since `start` / `cpu`."""
    wall_s = time.perf_counter() - start
    cpu_s = max(time.process_time() - cpu, 1e-9)
    return amount / wall_s, amount / cpu_s


def exchanges_per_second(count: int) -> tuple[float, float]:
    """Status round trips per wall second and per CPU second through the extension."""
    fw = Firmware(seed=0)
    request = struct.pack("<I15f", STATUS, *([0.0] * 15))
    exchange = fw.exchange
    start, cpu = time.perf_counter(), time.process_time()
    for _ in range(count):
        exchange(request)
    return _rates(count, start, cpu)


def board_size() -> str:
    """The board build's flash and RAM, or how to build it."""
    for folder in TARGET_DIRS:
        elf = folder / BOARD_ELF
        if elf.is_file():
            script = ROOT / "firmware" / "scripts" / "elf_size.py"
            result = subprocess.run(
                [sys.executable, str(script), str(elf)], capture_output=True, text=True, check=False
            )
            lines = [line for line in result.stdout.splitlines() if not line.startswith("  ")]
            return f"board build ({elf}):\n  " + "\n  ".join(lines or [result.stderr.strip()])
    return (
        "board build: not built (cd firmware && cargo build --release -p arborist-nucleo "
        "--target thumbv7em-none-eabihf)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--short", action="store_true", help="a quick smoke run (the test suite)")
    parser.add_argument("--sim-seconds", type=float, default=20.0)
    parser.add_argument("--exchanges", type=int, default=200_000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    sim_seconds, exchanges, rounds = (
        (0.5, 5_000, 1) if args.short else (args.sim_seconds, args.exchanges, args.rounds)
    )
    factors, rates = [], []
    for _ in range(max(1, rounds)):
        factors.append(realtime_factor(sim_seconds))
        rates.append(exchanges_per_second(exchanges))
    report("firmware+board+plant", "x real time", factors, SIM_TARGET_X)
    report("exchanges", "/s", rates, EXCHANGE_TARGET_PER_S)
    print(board_size())


def report(name: str, unit: str, figures: list[tuple[float, float]], target: float) -> None:
    """One line per clock: the median figure and its ratio to the target."""
    for clock, index in (("wall", 0), ("cpu", 1)):
        value = statistics.median(f[index] for f in figures)
        print(
            f"{name} ({clock}): {value:,.0f}{unit} "
            f"(target >= {target:,.0f}{unit}: {value / target:.2f}x the target)"
        )


if __name__ == "__main__":
    main()
