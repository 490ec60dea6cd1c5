"""Benchmark of arborist.kinematics: µs per call single and batched, points/s, ik_numeric accuracy.

Run: python bench/bench_kinematics.py [--quick | --short]. Prints each figure next to its target.
Timings are the best of several repeats (the machine is shared), so they show what the code
costs rather than what the neighbours are doing.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from arborist.kinematics import Arm


def best_seconds(fn: Callable[[], object], number: int, repeat: int) -> float:
    """Best mean time per call over `repeat` runs of `number` calls, in s."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - start) / number)
    return best


def reachable_sample(arm: Arm, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """n joint configurations drawn uniformly within limits, and their tool positions."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(arm.lower_rad, arm.upper_rad, (n, 3))
    return q, arm.fk(q)


def row(name: str, value: str, target: str = "") -> None:
    print(f"  {name:<44} {value:>16}   {target}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer repeats, smaller samples")
    parser.add_argument("--short", action="store_true", help="a smoke run of a few seconds")
    args = parser.parse_args()
    number, repeat = (2000, 3) if args.quick else (20000, 5)
    batch = 100_000
    if args.short:
        number, repeat, batch = 200, 1, 5_000

    arm = Arm.default()
    q_all, p_all = reachable_sample(arm, batch, seed=1)
    q1, p1 = q_all[0].copy(), p_all[0].copy()

    print(f"arborist.kinematics benchmark ({arm!r})")
    print("single call (µs per call):")
    for name, fn, target in (
        ("fk", lambda: arm.fk(q1), "target <= 5"),
        ("ik (closed form)", lambda: arm.ik(p1), "target <= 10"),
        ("jacobian", lambda: arm.jacobian(q1), "target <= 10"),
        ("ik_numeric (seeded from closed form)", lambda: arm.ik_numeric(p1), "target <= 50"),
        ("ik_numeric (from home)", lambda: arm.ik_numeric(p1, q0=arm.home_rad), ""),
        ("gravity_torques", lambda: arm.gravity_torques(q1, 0.05), ""),
        ("joint_velocity", lambda: arm.joint_velocity(q1, [0.1, 0.0, 0.0]), ""),
    ):
        n = number if "from home" not in name else number // 10
        row(name, f"{best_seconds(fn, n, repeat) * 1e6:.2f}", target)

    _, ok = arm.ik(p_all, "up", return_mask=True)
    p_up = p_all[ok]  # every point of the ik batch must be reachable, or ik raises
    b_repeat = 1 if args.short else 3 if args.quick else 7
    print(f"batched over {batch} points (µs per point, points/s):")
    for name, fn, count, target in (
        ("fk", lambda: arm.fk(q_all), batch, "target >= 5 M/s"),
        ("ik (closed form, elbow up)", lambda: arm.ik(p_up, "up"), len(p_up), "target >= 5 M/s"),
        ("jacobian", lambda: arm.jacobian(q_all), batch, ""),
        ("ik_numeric (seeded)", lambda: arm.ik_numeric(p_all), batch, ""),
    ):
        seconds = best_seconds(fn, 1, b_repeat)
        row(name, f"{seconds / count * 1e6:.4f} µs, {count / seconds / 1e6:.2f} M/s", target)

    n_acc = 300 if args.short else 2000 if args.quick else 10_000
    _, p_acc = reachable_sample(arm, n_acc, seed=2)
    print(f"ik_numeric over {n_acc} reachable targets:")
    singles = []
    errors = []
    for p in p_acc:
        start = time.perf_counter()
        result = arm.ik_numeric(p)
        singles.append(time.perf_counter() - start)
        errors.append(result.error_m)
    row(
        "seeded: median single-call time",
        f"{statistics.median(singles) * 1e6:.2f} µs",
        "target <= 50 µs",
    )
    row(
        "seeded: median / worst error",
        f"{np.median(errors):.1e} / {max(errors):.1e} m",
        "target worst < 1e-9 m",
    )
    homed = arm.ik_numeric(p_acc, q0=arm.home_rad)
    conv = homed.converged
    row(
        "from home: converged", f"{conv.mean() * 100:.1f} %", "(local method, one mirrored restart)"
    )
    row(
        "from home: iterations median / max",
        f"{np.median(homed.iterations):.0f} / {homed.iterations.max()}",
    )
    row("from home, converged: worst error", f"{homed.error_m[conv].max():.1e} m")


if __name__ == "__main__":
    main()
