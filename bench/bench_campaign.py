"""Campaign throughput: cases per second on 1 and 2 local Dask workers, and the overhead per case
against a bare `MissionRun` loop in one process.

Each round runs the same cases (missions/sort.yaml on the simulator, seeds 0..N-1, the default
world) four ways, interleaved (see ORDERS): bare (the validated mission loaded once, then
MissionRun start / loop / finish per case on a freshly powered simulated arm, as a campaign's
cases run, nothing else, with no cluster alive), the campaign in this process (workers=0: the
campaign's own work per case, fault draw, referee and store, without Dask), a campaign on a
1-worker cluster and one on a 2-worker cluster (run_campaign against the cluster's scheduler;
every run into a fresh store, so every case runs). Each cluster is
started and warmed (the mission loaded and run once on each worker, as the bare loop is
warmed) before its timing and closed after it; the start-up is printed apart, as a fixed cost
per campaign.

Two rates per way: the batch's (cases / wall time of the run of N) and the steady one, while
every worker has a case (the completions from the w-th to the (N-w)-th of w workers, w = 1
for bare and in process): the rate a long campaign keeps. A batch of N ends with workers
running dry one by one, a fixed cost per campaign like the start-up (about half a case on 2
workers: 4 % of a run of 24), which a campaign of a thousand cases does not feel. The targets
are on the steady rates: 2 workers >= 1.8x the cases per second of 1 (this machine has 2
cores) and the wall time per case on 1 worker <= 5 % over bare. Beside wall time: the CPU time
per case (of the runs, and of this process: client, scheduler thread and store) and the share
of this VM's CPU time the hypervisor stole during each way (/proc/stat), which is what makes
figures on this shared machine move from run to run; look at the spread over rounds.

    python bench/bench_campaign.py [--cases 24] [--rounds 4] [--short]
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


class Timing:
    """One way's run of the cases: wall s, CPU s (runs), CPU s here (client), completion times
    (s from the start, sorted) and the hypervisor's steal share meanwhile."""

    def __init__(self, wall_s: float, cpu_s: float, here_s: float, done_s: list[float], steal):
        self.wall_s, self.cpu_s, self.here_s = wall_s, cpu_s, here_s
        self.done_s, self.steal = sorted(done_s), steal

    def steady_rate(self, workers: int) -> float:
        """Cases per second from the workers-th completion to the (N - workers)-th."""
        first, last = workers - 1, len(self.done_s) - workers - 1
        if last <= first:
            return len(self.done_s) / self.wall_s
        return (last - first) / (self.done_s[last] - self.done_s[first])


def steal_share():
    """A function giving the share of CPU time stolen by the hypervisor since steal_share()
    was called (0..1; None where /proc/stat has no steal column)."""

    def read() -> tuple[int, int] | None:
        try:
            fields = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
        except OSError:
            return None
        if len(fields) < 8:
            return None
        ticks = [int(f) for f in fields[:8]]
        return ticks[7], sum(ticks)

    before = read()

    def since() -> float | None:
        after = read()
        if before is None or after is None or after[1] == before[1]:
            return None
        return (after[0] - before[0]) / (after[1] - before[1])

    return since


def bare(mission, seeds: range) -> Timing:
    """The cases as plain MissionRun runs in this process, each on a freshly powered simulated
    arm as a campaign's cases are (no flash saved by an earlier run: homed at set-up)."""
    from arborist.mission import MissionRun

    steal = steal_share()
    start, cpu, done = time.perf_counter(), time.process_time(), []
    for seed in seeds:
        run = MissionRun(
            mission, device="sim", seed=seed, device_options={"persist": False}, echo_warnings=False
        )
        run.start()
        outcome, reason = run.loop()
        run.finish(outcome, reason)
        if outcome != "success":
            sys.exit(f"seed {seed}: the mission ended '{outcome}': {reason}")
        done.append(time.perf_counter() - start)
    wall = time.perf_counter() - start
    return Timing(wall, time.process_time() - cpu, 0.0, done, steal())


def campaign(spec, **where) -> Timing:
    """The campaign's cases (a fresh store: all run) in this process or on a scheduler; both
    CPU figures are this process's (a cluster's caller puts its workers' in cpu_s)."""
    from arborist.campaign import run_campaign

    steal = steal_share()
    done: list[float] = []
    start, cpu = time.perf_counter(), time.process_time()
    with tempfile.TemporaryDirectory() as folder:
        result = run_campaign(
            spec, folder, on_case=lambda _: done.append(time.perf_counter() - start), **where
        )
    here = time.process_time() - cpu
    if result.ran != len(spec.seeds):
        sys.exit(f"expected {len(spec.seeds)} cases to run, {result.ran} did")
    return Timing(result.wall_s, here, here, done, steal())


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

    def campaign(self, spec) -> Timing:
        """The campaign's cases on this cluster; cpu_s is the workers' CPU time."""
        workers_cpu = sum(self.client.run(_cpu_s).values())
        timing = campaign(spec, scheduler=self.cluster.scheduler_address)
        timing.cpu_s = sum(self.client.run(_cpu_s).values()) - workers_cpu
        return timing

    def rss_mb(self) -> list[float]:
        return sorted(self.client.run(_rss_mb).values())

    def close(self) -> None:
        self._stack.close()


WORKERS = {"bare": 1, "in process": 1, "1 worker": 1, "2 workers": 2}
ORDERS = (
    ("in process", "bare", "1 worker", "2 workers"),
    ("2 workers", "1 worker", "bare", "in process"),
)
"""The ways' order in even and odd rounds. Each pair that is compared runs back to back (in
process against bare, bare against 1 worker, 1 worker against 2), one first in even rounds and
the other in odd ones, so a steady drift of the host's speed within a round falls on both
sides of a pair alike instead of on whichever runs later. (Its swings over tens of seconds,
a way's length, still move single rounds: read the spread over rounds.)"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=24, help="cases per measurement")
    parser.add_argument("--rounds", type=int, default=4, help="interleaved rounds")
    parser.add_argument("--short", action="store_true", help="6 cases, 1 round (a smoke run)")
    args = parser.parse_args()
    cases, rounds = (6, 1) if args.short else (args.cases, args.rounds)
    if cases < 6 or rounds < 1:
        parser.error("--cases must be >= 6 and --rounds >= 1")

    from arborist.campaign import CampaignSpec
    from arborist.campaign.execute import load_mission_for

    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    seeds = range(cases)
    spec = CampaignSpec.build(MISSION, seeds=seeds)
    world = spec.worlds[0]
    mission = load_mission_for(MISSION, world, {})
    bare(mission, range(1))  # imports and first-run costs out of the timing
    runs: dict[str, list[Timing]] = {name: [] for name in WORKERS}
    startup: dict[int, tuple[float, float]] = {}
    memory: dict[int, list[float]] = {}
    for k in range(rounds):
        for name in ORDERS[k % 2]:
            if name == "bare":
                timing = bare(mission, seeds)
            elif name == "in process":
                timing = campaign(spec, workers=0)
                timing.here_s = 0.0  # no client: all of it is the runs' CPU
            else:
                n = WORKERS[name]
                cluster = Cluster(n, world)
                try:
                    timing = cluster.campaign(spec)
                    startup[n], memory[n] = (cluster.start_s, cluster.warm_s), cluster.rss_mb()
                finally:
                    cluster.close()
            runs[name].append(timing)
    report(runs, cases, rounds, startup, memory)


def _rounds(values: list[float], form: str) -> str:
    return ", ".join(format(v, form) for v in values)


def report(runs, cases: int, rounds: int, startup, memory) -> None:
    median = statistics.median
    print(f"{cases} cases of {Path(MISSION).name} on the sim x {rounds} round(s), interleaved")
    steady = {
        name: [t.steady_rate(WORKERS[name]) for t in timings] for name, timings in runs.items()
    }
    for name, timings in runs.items():
        steals = [t.steal for t in timings if t.steal is not None]
        print(
            f"  {name:10s} {median(steady[name]):5.2f} cases/s steady, "
            f"{median([cases / t.wall_s for t in timings]):5.2f} batch "
            f"({median([t.wall_s for t in timings]):.1f} s per run of {cases}); CPU per case "
            f"{1000 * median([t.cpu_s for t in timings]) / cases:.0f} ms running + "
            f"{1000 * median([t.here_s for t in timings]) / cases:.0f} ms client"
            + (f"; stolen {median(steals):.0%}" if steals else "")
        )
    speedups = [two / one for one, two in zip(steady["1 worker"], steady["2 workers"], strict=True)]
    batch = [
        one.wall_s / two.wall_s
        for one, two in zip(runs["1 worker"], runs["2 workers"], strict=True)
    ]
    overheads = [b / w - 1 for w, b in zip(steady["1 worker"], steady["bare"], strict=True)]
    own = [c.cpu_s / b.cpu_s - 1 for c, b in zip(runs["in process"], runs["bare"], strict=True)]
    speedup, overhead = median(speedups), median(overheads)
    print(
        f"2 workers vs 1: {speedup:.2f}x steady (rounds: {_rounds(speedups, '.2f')}); "
        f"target >= {TARGET_SPEEDUP}x: {'meets' if speedup >= TARGET_SPEEDUP else 'MISSES'}"
    )
    print(f"  batch of {cases}, with the workers running dry: {median(batch):.2f}x "
          f"(rounds: {_rounds(batch, '.2f')})")  # fmt: skip
    print(
        f"campaign on 1 worker vs bare MissionRun: {overhead:+.1%} per case steady (rounds: "
        f"{_rounds(overheads, '+.1%')}); target <= {TARGET_OVERHEAD:.0%}: "
        f"{'meets' if overhead <= TARGET_OVERHEAD else 'MISSES'}"
    )
    print(
        f"  the campaign's own work per case (in process, CPU): {median(own):+.1%} "
        f"(rounds: {_rounds(own, '+.1%')})"
    )
    cpu_one = median([t.cpu_s for t in runs["1 worker"]])
    cpu_two = median([t.cpu_s + t.here_s for t in runs["2 workers"]])
    print(
        f"  from CPU time alone (two whole cores, nothing else running): "
        f"{2 * cpu_one / cpu_two:.2f}x (2 x a case's CPU on 1 worker / on 2, client included)"
    )
    cpu_bare = median([t.cpu_s for t in runs["bare"]])
    client = median([t.here_s for t in runs["1 worker"]])
    print(
        f"  in CPU time: the worker {cpu_one / cpu_bare - 1:+.1%}, with the client, scheduler "
        f"and store {(cpu_one + client) / cpu_bare - 1:+.1%}"
    )
    for n, (start_s, warm_s) in startup.items():
        print(
            f"cluster of {n}: start {start_s:.1f} s, first mission load and run {warm_s:.1f} s; "
            f"worker memory {', '.join(f'{m:.0f}' for m in memory[n])} MB RSS"
        )


if __name__ == "__main__":  # the workers (spawned processes) import this file again
    main()
