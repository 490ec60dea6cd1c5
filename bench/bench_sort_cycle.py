"""Sort cycle time per object in robot time, against the fastest the joint limits allow.

Runs missions/sort.yaml on the simulator (the firmware core in the loop) for a few seeds and
records every arm motion the skills make. For the same waypoints, the fastest is the sum of the
rest-to-rest moves at the joints' velocity and acceleration limits (trapezoidal profiles) plus the
time that is not motion and cannot be shortened by moving faster: the gripper's travel (close and
open) and the weighing window (settling and averaging). Target: cycle <= 1.3x fastest.

    python bench/bench_sort_cycle.py [--seeds 0 1 2] [--short]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from arborist.plugins import motion_exec

from arborist.drivers import connect
from arborist.mission import run_mission

ROOT = Path(__file__).resolve().parents[1]
TARGET_RATIO = 1.3


class MotionLog:
    """Wraps JointMotion.step to note each motion's planned duration and when it ended."""

    def __init__(self) -> None:
        self.motions: list[tuple[float, float, float]] = []  # (start_s, end_s, planned_s)
        self._step = motion_exec.JointMotion.step

    def __enter__(self) -> MotionLog:
        log, step = self, self._step

        def logged(motion, now_s):
            state = step(motion, now_s)
            if state.done or state.failed:
                log.motions.append((motion.start_s, now_s, motion.duration_s))
            return state

        motion_exec.JointMotion.step = logged
        return self

    def __exit__(self, *exc: object) -> None:
        motion_exec.JointMotion.step = self._step


def one_run(seed: int) -> dict[str, float]:
    with MotionLog() as log, tempfile.TemporaryDirectory() as tmp:
        result = run_mission(
            ROOT / "missions" / "sort.yaml", seed=seed, view=False,
            report_path=Path(tmp) / "r.json",
            connect=lambda device, mission, s, realtime: connect(device, seed=s),
        )  # fmt: skip
    if result.outcome != "success":
        sys.exit(f"seed {seed}: the sort mission ended {result.outcome}: {result.reason}")
    report = result.report.to_dict()
    objects = [o for o in report["objects"] if o.get("done", {}).get("placed")]
    start = min(o["detected"]["t_s"] for o in objects) + result.report.start_s
    end = max(o["done"]["t_s"] for o in objects) + result.report.start_s
    moves = [m for m in log.motions if start - 1e-9 <= m[0] and m[1] <= end + 1e-9]
    robot = result.mission.robot
    gripper_s = 2 * robot.gripper.travel_time_s  # close on it, open over the bin
    weigh_s = 0.25 + 0.3  # the weigh node's settle_s + window_s defaults
    fastest = sum(m[2] for m in moves) + len(objects) * (gripper_s + weigh_s)
    motion_taken = sum(m[1] - m[0] for m in moves)
    return {
        "objects": len(objects),
        "cycle_s": (end - start) / len(objects),
        "fastest_s": fastest / len(objects),
        "motion_s": motion_taken / len(objects),
        "motion_fastest_s": sum(m[2] for m in moves) / len(objects),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--short", action="store_true", help="a smoke run: seed 0 only")
    args = parser.parse_args()
    if args.short:
        args.seeds = [0]
    print("sort cycle per object, robot time (sim, missions/sort.yaml)")
    print(f"{'seed':>4} {'objects':>7} {'cycle s':>8} {'fastest s':>9} {'ratio':>6} "
          f"{'moves s':>8} {'fastest moves s':>15}")  # fmt: skip
    ratios = []
    for seed in args.seeds:
        r = one_run(seed)
        ratio = r["cycle_s"] / r["fastest_s"]
        ratios.append(ratio)
        print(f"{seed:>4} {r['objects']:>7} {r['cycle_s']:>8.3f} {r['fastest_s']:>9.3f} "
              f"{ratio:>6.3f} {r['motion_s']:>8.3f} {r['motion_fastest_s']:>15.3f}")  # fmt: skip
    worst = max(ratios)
    verdict = "meets" if worst <= TARGET_RATIO else "misses"
    print(f"worst ratio {worst:.3f} ({verdict} the target <= {TARGET_RATIO}x)")


if __name__ == "__main__":
    main()
