"""Tree tick overhead of the sort mission against plain py_trees on the same tree.

    python bench/bench_tick.py [MISSION] [--runs N] [--device mock|sim] [--short]

Runs the whole mission (default missions/sort.yaml) through the engine's public run API,
MissionRun, as `arborist run` does, and times every tick. A tick's time splits into:
- node work: the leaves' initialise/update/terminate (the skills' own work: rendering and
  reading a camera frame, planning a trajectory, sending setpoints), timed per call;
- tick hooks: the simulated world kept in step with the robot (sim and mock only);
- the engine's overhead: everything else (py_trees traversal of composites and decorators,
  status bookkeeping, blackboard access through ports, the runner's per-node counts).
The target applies to the overhead; the whole tick is printed beside it, with its median and
p95, so a slow skill shows up as what it is.

The baseline is plain py_trees on the same built tree: ticks alternate between the engine
(`MissionRun.tick()`) and a bare loop over the world's hooks then `for _ in root.tick(): pass`,
so both sides meet the same nodes in the same states and the same machine load. Its overhead
is the bare tick less the node work and the hooks, timed by the same stopwatches (whose own
cost thus weighs on both sides alike). Targets: engine overhead <= 50 µs per tick
(mean) and <= 1.3x plain py_trees' (medians). --short: one run, for the suite's smoke run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

from arborist.mission import MissionRun, default_registry, validate_mission

ROOT = Path(__file__).resolve().parents[1]
TARGET_US = 50.0
TARGET_RATIO = 1.3


class Stopwatch:
    """Accumulates the time spent inside wrapped callables during one tick."""

    def __init__(self) -> None:
        self.spent_s = 0.0

    def wrap(self, function: Callable) -> Callable:
        clock = time.perf_counter

        def timed(*args, **kwargs):
            start = clock()
            try:
                return function(*args, **kwargs)
            finally:
                self.spent_s += clock() - start

        return timed


def instrument(run: MissionRun, nodes: Stopwatch, hooks: Stopwatch) -> None:
    """Time every leaf's lifecycle calls and every tick hook of a started run."""
    for node in run.runner.root.iterate():
        if not node.children:
            for name in ("initialise", "update", "terminate"):
                setattr(node, name, nodes.wrap(getattr(node, name)))
    run.context.tick_hooks[:] = [hooks.wrap(hook) for hook in run.context.tick_hooks]


def bench(mission_path: Path, runs: int, device: str) -> dict[str, list[float]]:
    """Per-tick samples (s) of the whole tick, the node work, the hooks and the overhead."""
    mission, issues = validate_mission(mission_path, default_registry())
    if issues:
        sys.exit("\n".join(str(issue) for issue in issues))
    samples: dict[str, list[float]] = {
        "tick": [],
        "nodes": [],
        "hooks": [],
        "overhead": [],
        "plain": [],
    }
    clock = time.perf_counter
    for seed in range(runs):
        with MissionRun(mission, device=device, seed=seed) as run:
            run.start()
            nodes, hooks = Stopwatch(), Stopwatch()
            instrument(run, nodes, hooks)
            root = run.runner.root
            plain = False
            while True:
                nodes.spent_s = hooks.spent_s = 0.0
                if plain:  # the baseline: py_trees alone on the same tree
                    start = clock()
                    for hook in run.context.tick_hooks:  # the world steps, as in run.tick()
                        hook()
                    for _ in root.tick():
                        pass
                    total = clock() - start
                    samples["plain"].append(total - nodes.spent_s - hooks.spent_s)
                    status = root.status
                else:
                    start = clock()
                    status = run.tick()
                    total = clock() - start
                    samples["tick"].append(total)
                    samples["nodes"].append(nodes.spent_s)
                    samples["hooks"].append(hooks.spent_s)
                    samples["overhead"].append(total - nodes.spent_s - hooks.spent_s)
                plain = not plain
                ended = run.verdict(status)
                if ended is not None:
                    result = run.finish(*ended)
                    break
                run.robot.sleep(run.period_s)
            if result.outcome != "success":
                sys.exit(f"seed {seed}: the mission ended '{result.outcome}': {result.reason}")
    return samples


def _figures(samples: list[float]) -> str:
    us = sorted(s * 1e6 for s in samples)
    p95 = us[int(0.95 * (len(us) - 1))]
    return (
        f"mean {statistics.fmean(us):7.1f} µs   median {statistics.median(us):6.1f} µs   "
        f"p95 {p95:7.1f} µs"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mission", nargs="?", type=Path, default=ROOT / "missions/sort.yaml")
    parser.add_argument("--runs", type=int, default=5, help="whole missions, seeds 0..N-1")
    parser.add_argument("--device", default="mock", choices=("mock", "sim"))
    parser.add_argument("--short", action="store_true", help="one run (smoke test)")
    args = parser.parse_args()
    if args.short:
        args.runs = 1
    samples = bench(args.mission, args.runs, args.device)
    print(
        f"mission: {args.mission} on '{args.device}', {args.runs} runs, "
        f"{len(samples['tick'])} ticks"
    )
    print(f"whole tick           {_figures(samples['tick'])}")
    print(f"  node work (leaves) {_figures(samples['nodes'])}")
    print(f"  tick hooks (world) {_figures(samples['hooks'])}")
    print(f"  engine overhead    {_figures(samples['overhead'])}")
    print("plain py_trees, same tree and ticks (overhead: tick less node work, interleaved)")
    print(f"  py_trees overhead  {_figures(samples['plain'])}")
    mean_us = statistics.fmean(samples["overhead"]) * 1e6
    verdict = "meets" if mean_us <= TARGET_US else "MISSES"
    print(
        f"target <= {TARGET_US:.0f} µs engine overhead per tick (mean): {verdict} "
        f"({mean_us:.1f} µs)"
    )
    engine_us = statistics.median(samples["overhead"]) * 1e6
    plain_us = statistics.median(samples["plain"]) * 1e6
    ratio = engine_us / plain_us
    mean_ratio = mean_us / (statistics.fmean(samples["plain"]) * 1e6)
    verdict = "meets" if ratio <= TARGET_RATIO else "MISSES"
    print(
        f"target engine / plain py_trees <= {TARGET_RATIO} (medians: a loaded machine's "
        f"preemptions swing the means): {verdict} ({engine_us:.1f} µs / {plain_us:.1f} µs = "
        f"{ratio:.2f}x; means {mean_ratio:.2f}x)"
    )


if __name__ == "__main__":
    main()
