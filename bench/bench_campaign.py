"""Campaign throughput: cases per second on 1 and 2 local Dask workers, and the overhead per case
against a bare `MissionRun` loop in one process.

Each round runs the same cases (missions/sort.yaml on the simulator, seeds 0..N-1, the default
world) four ways, interleaved: bare (the validated mission loaded once, then MissionRun start /
loop / finish per case, nothing else, with no cluster alive), the campaign in this process
(workers=0: the campaign's own work per case, fault draw, referee and store, without Dask),
a campaign on a 1-worker cluster and one on a 2-worker cluster (run_campaign against the
cluster's scheduler; every run into a fresh store, so every case runs). Each cluster is
started and warmed (the mission loaded and run once on each worker, as the bare loop is
warmed) before its timing and closed after it; the start-up is printed apart, as a fixed cost
per campaign. Beside wall time, the CPU time per case is printed (of the runs, and of this
process: client, scheduler thread and store); it depends less on what else the machine runs.
Targets: 2 workers >= 1.8x the cases per second of 1 (this machine has 2 cores) and the
campaign's wall time per case on 1 worker <= 5 % over bare. On a shared machine look at the
spread over rounds and at the CPU figures.

    python bench/bench_campaign.py [--cases 24] [--rounds 3] [--short]
"""

from __future__ import annotations

import argparse
import logging
import statistics
import sys
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MISSION = str(ROOT / "missions/sort.yaml")
TARGET_SPEEDUP = 1.8
TARGET_OVERHEAD = 0.05


def bare(mission, seeds: range) -> tuple[float, float]:
    """(wall s, CPU s) for the cases as plain MissionRun runs in this process."""
    from arborist.mission import MissionRun

    start, cpu = time.perf_counter(), time.process_time()
    for seed in seeds:
        run = MissionRun(mission, device="sim", seed=seed)
        run.start()
        outcome, reason = run.loop()
        run.finish(outcome, reason)
        if outcome != "success":
            sys.exit(f"seed {seed}: the mission ended '{outcome}': {reason}")
    return time.perf_counter() - start, time.process_time() - cpu


def in_process(spec) -> tuple[float, float]:
    """(wall s, CPU s) for the campaign's cases run in this process (workers=0)."""
    from arborist.campaign import run_campaign

    start, cpu = time.perf_counter(), time.process_time()
    with tempfile.TemporaryDirectory() as folder:
        result = run_campaign(spec, folder, workers=0)
    if result.ran != len(spec.seeds):
        sys.exit(f"expected {len(spec.seeds)} cases to run, {result.ran} did")
    return time.perf_counter() - start, time.process_time() - cpu


def _rss_mb() -> float:
    import psutil

    return psutil.Process().memory_info().rss / 1e6


def _cpu_s() -> float:
    return time.process_time()


def _warm(mission: str, world: str) -> int:
    """On a worker: load the mission and run it once, as bare() is warmed in this process."""
    from arborist.campaign.execute import load_mission_for

    bare(load_mission_for(mission, world, {}), range(1))
    return 1


class Cluster:
    """A local cluster of n worker processes, started and warmed; closed on exit."""

    def __init__(self, workers: int, world: str):
        from distributed import Client

        from arborist.campaign.runner import local_cluster

        start = time.perf_counter()
        self._stack = ExitStack()
        self.cluster = self._stack.enter_context(local_cluster(workers))
        self.client = self._stack.enter_context(Client(self.cluster))
        self.start_s = time.perf_counter() - start
        self.client.run(_warm, MISSION, world)
        self.warm_s = time.perf_counter() - start - self.start_s

    def campaign(self, spec) -> tuple[float, float, float]:
        """(wall s, workers' CPU s, this process's CPU s: client, scheduler and store) for the
        campaign's cases on this cluster (a fresh store: all of them run)."""
        from arborist.campaign import run_campaign

        workers_cpu = sum(self.client.run(_cpu_s).values())
        cpu = time.process_time()
        with tempfile.TemporaryDirectory() as folder:
            result = run_campaign(spec, folder, scheduler=self.cluster.scheduler_address)
        if result.ran != len(spec.seeds):
            sys.exit(f"expected {len(spec.seeds)} cases to run, {result.ran} did")
        here = time.process_time() - cpu
        return result.wall_s, sum(self.client.run(_cpu_s).values()) - workers_cpu, here

    def rss_mb(self) -> list[float]:
        return sorted(self.client.run(_rss_mb).values())

    def close(self) -> None:
        self._stack.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=24, help="cases per measurement")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds")
    parser.add_argument("--short", action="store_true", help="4 cases, 1 round (a smoke run)")
    args = parser.parse_args()
    cases, rounds = (4, 1) if args.short else (args.cases, args.rounds)

    from arborist.campaign import CampaignSpec
    from arborist.campaign.execute import load_mission_for

    logging.getLogger("distributed").setLevel(logging.ERROR)
    seeds = range(cases)
    spec = CampaignSpec.build(MISSION, seeds=seeds)
    world = spec.worlds[0]
    mission = load_mission_for(MISSION, world, {})
    bare(mission, range(1))  # imports and first-run costs out of the timing
    wall: dict[str, list[float]] = {"bare": [], "in process": [], "1 worker": [], "2 workers": []}
    cpu: dict[str, list[float]] = {name: [] for name in wall}  # runs (bare) or workers
    client_cpu: dict[str, list[float]] = {name: [] for name in wall}
    startup: dict[int, tuple[float, float]] = {}
    memory: dict[int, list[float]] = {}
    for _ in range(rounds):
        for name in wall:
            if name == "bare":
                (w, c), here = bare(mission, seeds), 0.0
            elif name == "in process":
                (w, c), here = in_process(spec), 0.0
            else:
                n = int(name[0])
                cluster = Cluster(n, world)
                try:
                    w, c, here = cluster.campaign(spec)
                    startup[n], memory[n] = (cluster.start_s, cluster.warm_s), cluster.rss_mb()
                finally:
                    cluster.close()
            wall[name].append(w)
            cpu[name].append(c)
            client_cpu[name].append(here)

    print(f"{cases} cases of {Path(MISSION).name} on the sim x {rounds} round(s), interleaved")
    for name, samples in wall.items():
        rates = [cases / t for t in samples]
        print(
            f"  {name:10s} {statistics.median(rates):6.2f} cases/s  "
            f"({cases / max(rates):.2f}-{cases / min(rates):.2f} s per run of {cases}; "
            f"{1000 * statistics.median(samples) / cases:.0f} ms wall per case; CPU per case "
            f"{1000 * statistics.median(cpu[name]) / cases:.0f} ms running + "
            f"{1000 * statistics.median(client_cpu[name]) / cases:.0f} ms client)"
        )
    speedups = [one / two for one, two in zip(wall["1 worker"], wall["2 workers"], strict=True)]
    overheads = [w / b - 1 for w, b in zip(wall["1 worker"], wall["bare"], strict=True)]
    cpu_overhead = statistics.median(cpu["1 worker"]) / statistics.median(cpu["bare"]) - 1
    cpu_total = statistics.median(
        [c + h for c, h in zip(cpu["1 worker"], client_cpu["1 worker"], strict=True)]
    )
    cpu_total_overhead = cpu_total / statistics.median(cpu["bare"]) - 1
    speedup, overhead = statistics.median(speedups), statistics.median(overheads)
    own = [c / b - 1 for c, b in zip(cpu["in process"], cpu["bare"], strict=True)]
    print(
        f"2 workers vs 1: {speedup:.2f}x (rounds: {', '.join(f'{s:.2f}' for s in speedups)}); "
        f"target >= {TARGET_SPEEDUP}x: {'meets' if speedup >= TARGET_SPEEDUP else 'MISSES'}"
    )
    print(
        f"campaign on 1 worker vs bare MissionRun: {overhead:+.1%} per case (rounds: "
        f"{', '.join(f'{o:+.1%}' for o in overheads)}); target <= {TARGET_OVERHEAD:.0%}: "
        f"{'meets' if overhead <= TARGET_OVERHEAD else 'MISSES'}"
    )
    print(
        f"  the campaign's own work per case (in process, CPU): {statistics.median(own):+.1%} "
        f"(rounds: {', '.join(f'{o:+.1%}' for o in own)})"
    )
    print(
        f"  in CPU time: the worker {cpu_overhead:+.1%}, with the client, scheduler and store "
        f"{cpu_total_overhead:+.1%}"
    )
    for n, (start_s, warm_s) in startup.items():
        print(
            f"cluster of {n}: start {start_s:.1f} s, first mission load and run {warm_s:.1f} s; "
            f"worker memory {', '.join(f'{m:.0f}' for m in memory[n])} MB RSS"
        )


if __name__ == "__main__":  # the workers (spawned processes) import this file again
    main()
