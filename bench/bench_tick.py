"""Tree tick overhead of a sort-shaped mission on the mock device (target <= 50 µs per tick).

    python bench/bench_tick.py [MISSION] [--runs N]

Prints the mean and 95th-percentile time of one tree tick (py_trees traversal, node updates,
status counting; no observers) and of one whole loop step (tick + robot.sleep on the mock).
MISSION defaults to missions/examples/sort_shaped.yaml; point it at missions/sort.yaml once
the robot skills exist.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from py_trees.common import Status

from arborist.drivers import connect
from arborist.mission import Context, RunReport, default_registry, validate_mission
from arborist.mission.run import Runner

ROOT = Path(__file__).resolve().parents[1]
TARGET_US = 50.0


def _registry():
    registry = default_registry()
    if registry.get("wait") is None:  # installed metadata predates the entry points
        import importlib.metadata
        import tomllib

        project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
        for name, value in project["entry-points"]["arborist.plugins"].items():
            entry = importlib.metadata.EntryPoint(name, value, "arborist.plugins")
            registry.register(entry.load(), name)
        print("note: plugins loaded from pyproject.toml (run pip install -e . to refresh)")
    return registry


def bench(mission_path: Path, runs: int) -> tuple[list[float], list[float]]:
    mission, issues = validate_mission(mission_path, _registry())
    if issues:
        sys.exit("\n".join(str(i) for i in issues))
    tick_s: list[float] = []
    step_s: list[float] = []
    for seed in range(runs):
        robot = connect("mock", robot=mission.robot, seed=seed)
        context = Context(
            mission,
            mission.robot,
            RunReport(mission.name, "mock", seed, robot.now),
            robot=robot,
            seed=seed,
        )
        runner = Runner(mission, context, [])
        runner.seed_blackboard()
        runner.root.setup_with_descendants()
        period_s = 1.0 / mission.rate_hz
        clock = time.perf_counter
        while True:
            start = clock()
            status = runner.tick()
            ticked = clock()
            if status is not Status.RUNNING:
                break
            robot.sleep(period_s)
            tick_s.append(ticked - start)
            step_s.append(clock() - start)
        robot.close()
    return tick_s, step_s


def _figures(samples: list[float]) -> str:
    us = sorted(s * 1e6 for s in samples)
    p95 = us[int(0.95 * (len(us) - 1))]
    return f"mean {statistics.fmean(us):7.1f} µs   p95 {p95:7.1f} µs   ({len(us)} ticks)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "mission", nargs="?", type=Path, default=ROOT / "missions/examples/sort_shaped.yaml"
    )
    parser.add_argument("--runs", type=int, default=20, help="whole missions to run (default 20)")
    args = parser.parse_args()
    tick_s, step_s = bench(args.mission, args.runs)
    print(f"mission: {args.mission}")
    print(f"tree tick            {_figures(tick_s)}")
    print(f"tick + mock sleep    {_figures(step_s)}")
    mean_us = statistics.fmean(tick_s) * 1e6
    verdict = "meets" if mean_us <= TARGET_US else "MISSES"
    print(f"target <= {TARGET_US:.0f} µs per tree tick: {verdict} ({mean_us:.1f} µs)")


if __name__ == "__main__":
    main()
