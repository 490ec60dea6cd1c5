"""Every benchmark under bench/ runs in its short mode and prints its figures, so none rots.

Each `bench/*.py` (found afresh, so new benchmarks join without an edit here) runs as its own
process with `--short`. A benchmark whose module sets `NEEDS_BROWSER = True` is skipped when
Chromium is not installed, as the browser tests are; bench_view needs none (without Chromium it
measures the scene without a browser).
"""

from __future__ import annotations

import ast
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = sorted(p for p in (ROOT / "bench").glob("*.py") if not p.name.startswith("_"))
"""Each bench/*.py but the helpers they share (`_*.py`)."""
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
TIMEOUT_S = 300
FIGURE = re.compile(r"\d+\.\d+|\d+\s*(%|x\b|µs|us|ms|s\b|/s|Hz)")
"""A measured figure: a decimal number, or a whole one with a unit."""


def needs_browser(path: Path) -> bool:
    """Whether the benchmark's module sets NEEDS_BROWSER = True (read, not imported)."""
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "NEEDS_BROWSER" for t in node.targets
        ):
            return isinstance(node.value, ast.Constant) and node.value.value is True
    return False


def test_there_are_benchmarks_to_run():
    assert len(BENCHMARKS) >= 10, BENCHMARKS


@pytest.mark.parametrize("path", BENCHMARKS, ids=lambda p: p.stem)
def test_benchmark_runs_short_and_prints_figures(path):
    if needs_browser(path) and CHROMIUM is None:
        pytest.skip("chromium is not installed")
    done = subprocess.run(
        [sys.executable, str(path), "--short"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        check=False,
    )
    output = f"--- stdout\n{done.stdout}\n--- stderr\n{done.stderr}"
    assert done.returncode == 0, output
    assert "Traceback" not in done.stderr, output
    figures = [line for line in done.stdout.splitlines() if FIGURE.search(line)]
    assert len(figures) >= 2, output


def test_the_recording_benchmark_measures_beside_a_memory_neighbour_and_stops_it():
    done = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "bench_recording.py"), "--short", "--contended"],
        cwd=ROOT, capture_output=True, text=True, timeout=TIMEOUT_S, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    contended = done.stdout.split("memory contention", 1)[1]
    assert re.search(r"ratio recorded / unrecorded: \d+\.\d+", contended), done.stdout
    left = [p for p in Path("/proc").glob("[0-9]*") if _cmdline(p).find("a += 1.0") >= 0]
    assert not left, "the memory neighbour outlived the benchmark"


def _cmdline(proc: Path) -> str:
    try:
        return (proc / "cmdline").read_bytes().decode(errors="replace")
    except OSError:
        return ""
