"""Cost of recording a run, and of the tick observers as the tree grows.

    python bench/bench_recording.py [--rounds N] [--contended] [--short]

1. The sort mission on the simulator (fast mode), run to its end through MissionRun, without
   a recording and with one (the MCAP file beside the report, as `arborist run` does), in
   rotating order with an A/A control (unrecorded again: the noise floor), `rounds` times
   each. Printed: the median wall time of each side, the median of the paired ratios recorded
   / unrecorded (target <= 1.15), and the same for the process's CPU time.
2. Observer time per tick on synthetic trees of 10, 1 000 and 10 000 nodes (a sequence of
   leaves, one of which runs at a time, as a mission's tree does): the terminal view (line
   mode), the recorder and both together: what they add to the Runner's tick, change
   detection and snapshot included (target <= 1 ms per tick at 10 000 nodes).

--contended: the runs again with a neighbour process streaming through a 64 MiB array on the
other core, as another program on a shared machine does. The recorder's share is memory-bound:
it grows under that contention more than the run's own work does (other tenants of a shared
host cause the same, unasked); this reproduces it on demand.

--short: 1 round and the smaller trees only, for the suite's smoke run.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import py_trees
from _interleave import rotated

from arborist.mission import MissionRun, default_registry, validate_mission

ROOT = Path(__file__).resolve().parents[1]
TARGET_RATIO = 1.15
TARGET_OBSERVER_MS = 1.0


def sort_run(mission, record: bool, folder: Path, seed: int = 0) -> tuple[float, float]:
    """Wall and CPU time (s) of one whole sort run, recorded or not."""
    start, cpu = time.perf_counter(), time.process_time()
    with MissionRun(
        mission, device="sim", seed=seed, record=record, report_path=folder / f"sort-{seed}.json"
    ) as run:
        run.start()
        outcome, reason = run.loop()
        result = run.finish(outcome, reason)
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    if result.outcome != "success":
        sys.exit(f"the sort mission ended '{result.outcome}': {result.reason}")
    return elapsed, cpu


def bench_runs(rounds: int) -> dict[str, float]:
    mission, issues = validate_mission(ROOT / "missions/sort.yaml", default_registry())
    if issues:
        sys.exit("\n".join(str(issue) for issue in issues))
    off, on, ctl = [], [], []
    cpu: dict[str, list[float]] = {"off": [], "on": [], "ctl": []}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sort_run(mission, True, folder)  # warm up: imports, caches
        for k in range(rounds):
            order = rotated(k)
            for side in order:
                spent, used = sort_run(mission, side == "on", folder)
                {"off": off, "on": on, "ctl": ctl}[side].append(spent)
                cpu[side].append(used)
        size = (folder / "sort-0.mcap").stat().st_size
    ratios = [b / a for a, b in zip(off, on, strict=True)]
    noise = [b / a for a, b in zip(off, ctl, strict=True)]
    cpu_ratios = [b / a for a, b in zip(cpu["off"], cpu["on"], strict=True)]
    return {
        "cpu_off": statistics.median(cpu["off"]),
        "cpu_on": statistics.median(cpu["on"]),
        "cpu_ratio": statistics.median(cpu_ratios),
        "off": statistics.median(off),
        "on": statistics.median(on),
        "ratio": statistics.median(ratios),
        "noise": statistics.median(noise),
        "bytes": size,
    }


NEIGHBOUR = """
import sys
import numpy as np
from arborist.view.lifetime import die_with_parent
die_with_parent(int(sys.argv[1]))  # never outlives the benchmark, even a killed one
a = np.ones(64 * 2**20 // 8)  # 64 MiB: far past the caches
while True:
    a += 1.0
"""


@contextlib.contextmanager
def memory_neighbour() -> Iterator[None]:
    """A process streaming through a 64 MiB array for as long as the block runs."""
    proc = subprocess.Popen([sys.executable, "-c", NEIGHBOUR, str(os.getpid())])
    try:
        time.sleep(0.5)  # its array allocated and being swept
        yield
    finally:
        proc.kill()
        proc.wait()


def print_runs(r: dict[str, float], label: str) -> None:
    verdict = "OK" if r["ratio"] <= TARGET_RATIO else "MISSED"
    print(f"  unrecorded: {r['off']:.3f} s wall (median){label}")
    print(f"  recorded:   {r['on']:.3f} s wall (median), MCAP file {r['bytes'] / 1024:.0f} KiB")
    print(
        f"  ratio recorded / unrecorded: {r['ratio']:.3f} (median of pairs; target <= "
        f"{TARGET_RATIO})  {verdict}"
    )
    print(f"  A/A control, unrecorded / unrecorded: {r['noise']:.3f} (the noise floor)")
    print(
        f"  CPU time of the process: {r['cpu_off']:.3f} s unrecorded, {r['cpu_on']:.3f} s "
        f"recorded, ratio {r['cpu_ratio']:.3f} (steadier than wall time on a loaded machine)"
    )


class _Leaf(py_trees.behaviour.Behaviour):
    """A leaf that runs for `ticks` ticks, then succeeds."""

    def __init__(self, name: str, ticks: int):
        super().__init__(name)
        self.ticks = ticks
        self.left = ticks

    def initialise(self) -> None:
        self.left = self.ticks

    def update(self) -> py_trees.common.Status:
        self.left -= 1
        return py_trees.common.Status.SUCCESS if self.left <= 0 else py_trees.common.Status.RUNNING


def synthetic_tree(nodes: int) -> py_trees.behaviour.Behaviour:
    """About `nodes` nodes: a memory sequence of sequences of 9 leaves, under a repeat."""
    groups = []
    for g in range(max(1, nodes // 10)):
        leaves = [_Leaf(f"leaf {g}.{k}", 3) for k in range(9)]
        groups.append(py_trees.composites.Sequence(f"group {g}", memory=True, children=leaves))
    return py_trees.decorators.Repeat(
        "forever", py_trees.composites.Sequence("all", memory=True, children=groups), -1
    )


class _Clock:
    """Stands in for a robot: its clock only (observers read time from the snapshot)."""

    def __init__(self) -> None:
        self.t = 0.0
        self.telemetry = None

    def now(self) -> float:
        return self.t


def observer_cost(nodes: int, which: str, ticks: int) -> float:
    """Mean cost (ms) the observers add to a tick of a synthetic tree: the Runner's tick with
    them (change detection, snapshot, the observers) less its tick without any, on two copies
    of the tree ticked alternately."""
    from arborist.mission.run import Runner
    from arborist.mission.terminal import TerminalView
    from arborist.recording.recorder import RunRecorder

    with tempfile.TemporaryDirectory() as tmp:
        observers: list = []
        recorder = None
        if which in ("terminal", "both"):
            observers.append(TerminalView(io.StringIO(), live=False))
        if which in ("recorder", "both"):
            recorder = RunRecorder(Path(tmp) / "r.mcap")
            observers.append(recorder)
        runners = []
        for side in (observers, []):
            root = synthetic_tree(nodes)
            root.setup_with_descendants()
            context = type("Context", (), {"robot": _Clock(), "tick_hooks": []})()
            runners.append(Runner.of_tree(root, context, side))
        if recorder is not None:
            recorder.follow_runner(runners[0])
        spent = [0.0, 0.0]
        clock = time.perf_counter
        for _ in range(ticks):
            for k, runner in enumerate(runners):
                runner.robot.t += 0.01
                start = clock()
                runner.tick()
                spent[k] += clock() - start
        if recorder is not None:
            recorder.close()
    return 1e3 * (spent[0] - spent[1]) / ticks


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=12, help="recorded/unrecorded pairs")
    parser.add_argument(
        "--contended", action="store_true", help="the runs again beside a memory-streaming process"
    )
    parser.add_argument("--short", action="store_true", help="a quick smoke run")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be at least 1, got {args.rounds}")
    rounds = 1 if args.short else args.rounds
    print(f"1. the sort mission on 'sim', unrecorded vs recorded ({rounds} rounds, interleaved)")
    print_runs(bench_runs(rounds), "")
    if args.contended:
        print("   the same beside a process streaming through 64 MiB (memory contention):")
        with memory_neighbour():
            print_runs(bench_runs(rounds), ", contended")
    print("2. what the observers add to a tick, synthetic trees")
    sizes = (10, 1000) if args.short else (10, 1000, 10000)
    ticks = 200 if args.short else 2000
    for nodes in sizes:
        figures = {w: observer_cost(nodes, w, ticks) for w in ("terminal", "recorder", "both")}
        line = "  ".join(f"{w} {ms * 1e3:8.1f} µs" for w, ms in figures.items())
        verdict = "OK" if figures["both"] <= TARGET_OBSERVER_MS else "MISSED"
        print(f"  {nodes:6d} nodes: {line}   (target <= {TARGET_OBSERVER_MS:g} ms)  {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
