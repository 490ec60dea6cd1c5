"""Benchmark of arborist.motion: cost of building and sampling each trajectory type.

Run: python bench/bench_motion.py [--short]. Prints µs per construction and ns per sampled time
point (10 000 times per sample call), best of several repeats.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from arborist.kinematics import Arm
from arborist.motion import TaskSpaceTrajectory, ViaPointPath, cubic, fastest, quintic, trapezoid


def best_seconds(fn: Callable[[], object], number: int, repeat: int = 5) -> float:
    """Best mean time per call over `repeat` runs of `number` calls, in s."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - start) / number)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--short", action="store_true", help="a smoke run: one repeat, fewer calls")
    short = parser.parse_args().short
    builds, samples, repeat = (10, 2, 1) if short else (200, 20, 5)
    arm = Arm.default()
    robot = arm.robot
    q0, qf = arm.home_rad, np.array([0.8, 1.2, -0.4])
    p0, pf = arm.fk(q0), np.array([0.15, 0.12, 0.05])
    via = np.array([q0, [0.3, 1.0, 0.2], [0.6, 1.1, -0.2], qf])
    builders = {
        "cubic (joint)": lambda: cubic(q0, qf, 2.0),
        "quintic (joint)": lambda: quintic(q0, qf, 2.0),
        "trapezoid (joint, fastest)": lambda: trapezoid(
            q0, qf, robot.max_velocity_rad_s, robot.max_accel_rad_s2
        ),
        "fastest quintic from robot limits": lambda: fastest(q0, qf, robot, "quintic"),
        "via-point path, 4 points, quintic": lambda: ViaPointPath(via, [0, 1, 2, 3], "quintic"),
        "task-space cubic (checks 201 IK)": lambda: TaskSpaceTrajectory(arm, cubic(p0, pf, 2.0)),
    }
    times = np.linspace(-0.1, 2.1, 10_000)
    print("arborist.motion benchmark")
    print(f"  {'trajectory':<36} {'build µs':>10} {'sample ns/point':>16}")
    for name, build in builders.items():
        traj = build()
        t_build = best_seconds(build, builds, repeat)
        t_sample = best_seconds(lambda traj=traj: traj.sample(times), samples, repeat)
        print(f"  {name:<36} {t_build * 1e6:>10.1f} {t_sample / len(times) * 1e9:>16.1f}")


if __name__ == "__main__":
    main()
