"""Benchmark: auto-tuned gains against the shipped defaults on a standard move set (simulator).

The move set is four joint-space moves through the workspace, each the fastest quintic within the
arm's velocity and acceleration limits, streamed as setpoints with velocity feed-forward every 5 ms
and then held for 0.6 s. For each gain set, payload and gravity feed-forward setting it prints: RMS
and peak tracking error during the moves (mrad, worst joint), overshoot past the final pose (% of
the move, worst joint and move) and settling time after each trajectory ends (s, until every joint
stays within 0.003 rad, two encoder ticks, of the final pose; worst move). The tuned schedule comes
from `tune_schedule` with the default classes and budget, run first (its time is printed too).

    python bench/bench_tuning.py [--budget N] [--seed N] [--short]
"""

from __future__ import annotations

import argparse
import math
import time

import msgspec
import numpy as np

from arborist.drivers.homing import connect_homed
from arborist.motion import fastest
from arborist.robot import RobotDescription
from arborist.tuning import DEFAULT_BUDGET, sim_factory, tune_schedule
from arborist.tuning.report import format_table
from arborist.tuning.schedule import select_entry

MOVES_DEG = [[40.0, 70.0, 30.0], [-40.0, 30.0, -30.0], [0.0, 100.0, 60.0], [0.0, 45.0, 0.0]]
PERIOD_S = 0.005
HOLD_S = 0.6
SETTLE_BAND_RAD = 0.003
"""Two encoder ticks: the moves track so closely that a 2 % band is met on arrival."""


def run_moves(gains, payload_kg: float, gravity_compensation: bool, seed: int) -> dict:
    """Stream the move set with per-joint gains (kp, ki, kd arrays); return the figures."""
    description = RobotDescription.default()
    with connect_homed("sim", seed=seed, poll_ms=5) as robot:
        robot.set_gains(*gains)
        robot.configure(gravity_compensation=gravity_compensation)
        robot.plant.set_payload(payload_kg)
        robot.sleep(0.5)
        q_from = robot.status().q.copy()
        errors, overshoots, settlings = [], [], []
        for target_deg in MOVES_DEG:
            target = np.radians(target_deg)
            trajectory = fastest(q_from, target, description, "quintic")
            steps = math.ceil(trajectory.duration / PERIOD_S)
            for k in range(1, steps + 1):
                q, qd, _ = trajectory.sample(min(k * PERIOD_S, trajectory.duration))
                robot.move_joints(q, qd)
                robot.sleep(PERIOD_S)
                errors.append(robot.status().q - q)
            robot.move_joints(target)
            distance = np.abs(target - q_from)
            band = np.full(3, SETTLE_BAND_RAD)
            direction = np.sign(target - q_from)
            tail, times = [], []
            t_end = robot.now()
            while robot.now() - t_end < HOLD_S - 1e-9:
                robot.sleep(PERIOD_S)
                tail.append(robot.status().q)
                times.append(robot.now() - t_end)
            tail = np.array(tail)
            past = ((tail - target) * direction).max(axis=0)
            moved = distance > 1e-6
            overshoots.append(
                float((np.maximum(past, 0) / np.where(moved, distance, 1))[moved].max())
            )
            outside = np.flatnonzero((np.abs(tail - target) > band).any(axis=1))
            if outside.size == 0:
                settlings.append(0.0)
            elif outside[-1] == len(times) - 1:
                settlings.append(math.inf)
            else:
                settlings.append(times[outside[-1] + 1])
            q_from = target
    errors = np.array(errors)
    return {
        "rms_mrad": float(np.sqrt((errors**2).mean(axis=0)).max() * 1000),
        "peak_mrad": float(np.abs(errors).max() * 1000),
        "overshoot_pct": 100.0 * max(overshoots),
        "settling_s": max(settlings),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=DEFAULT_BUDGET)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--short", action="store_true", help="a smoke run: budget 2, no payload")
    args = parser.parse_args()
    if args.short:
        args.budget = 2

    description = RobotDescription.default()
    started = time.perf_counter()
    schedule = tune_schedule(description, sim_factory(seed=args.seed), budget=args.budget)
    tuned_s = time.perf_counter() - started
    runs = sum(len(t.evaluations) for t in schedule.tunings)
    print(
        f"tune_schedule: {runs} simulated step responses in {tuned_s:.1f} s "
        f"({1000 * tuned_s / runs:.0f} ms each); all targets met: {schedule.all_met}"
    )

    tuned = msgspec.structs.replace(description, gain_schedule=tuple(schedule.entries))
    default_gains = tuple(
        np.array([getattr(j.gains, k) for j in description.joints]) for k in ("kp", "ki", "kd")
    )
    rows = []
    started = time.perf_counter()
    for payload_g in (0.0,) if args.short else (0.0, 200.0):
        entry = select_entry(tuned, payload_g)
        tuned_gains = tuple(
            np.array([getattr(g, k) for g in entry.gains]) for k in ("kp", "ki", "kd")
        )
        for gc in (True, False):
            for label, gains in (
                ("default", default_gains),
                (f"tuned:{entry.payload_class}", tuned_gains),
            ):
                figures = run_moves(gains, payload_g / 1000.0, gc, args.seed)
                rows.append(
                    [
                        f"{payload_g:g}",
                        "on" if gc else "off",
                        label,
                        f"{figures['rms_mrad']:.2f}",
                        f"{figures['peak_mrad']:.2f}",
                        f"{figures['overshoot_pct']:.1f}",
                        "-"
                        if math.isinf(figures["settling_s"])
                        else f"{figures['settling_s']:.3f}",
                    ]
                )
    moves_s = time.perf_counter() - started
    print(
        f"\nmove set: {len(MOVES_DEG)} fastest quintic joint moves, {len(rows)} runs "
        f"in {moves_s:.1f} s"
    )
    headers = [
        "payload g",
        "gc",
        "gains",
        "rms err mrad",
        "peak err mrad",
        "overshoot %",
        "settling s",
    ]
    print(format_table(headers, rows))


if __name__ == "__main__":
    main()
