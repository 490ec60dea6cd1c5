"""The firmware benchmark's smoke run: `bench/bench_firmware.py --short` runs and prints figures."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_short_bench_prints_rates_ratios_and_the_board_size() -> None:
    result = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "bench_firmware.py"), "--short"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    out = result.stdout
    for name in ("firmware+board+plant (wall)", "firmware+board+plant (cpu)", "exchanges (cpu)"):
        line = next(line for line in out.splitlines() if line.startswith(name))
        assert re.search(r": [\d,]+(x real time|/s) \(target >= .*: \d+\.\d\dx the target\)", line)
    assert "board build" in out
