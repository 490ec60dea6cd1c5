"""Numeric IK, one target per call: `Arm.ik_numeric` against the Robotics Toolbox's C++ `ik_LM`.

    python bench/bench_ik.py [--targets 10000] [--short]

The same arm is built in the Robotics Toolbox (roboticstoolbox-python, `pip install -e .[bench]`)
from the robot description's DH table (a DHRobot of RevoluteDH links with the same offsets and
limits); both models must give the same tool position. Random reachable targets (tool positions
of joint angles drawn uniformly within limits) are solved from the home pose and from random
starts, the same start for both solvers; each target is timed for both in turn (interleaved),
three times, keeping each solver's fastest (the machine is shared: a preempted call is noise).
ik_LM is position-only (mask 1,1,1,0,0,0), within joint limits, one search (no random restarts)
of up to 100 iterations, stopping at the same 1e-12 m (its residual ½·|e|² <= 5e-25 m²), called
on the arm's ETS built once (DHRobot.ik_LM rebuilds the ETS in Python on every call, ~170 µs).
Target: mean time per target ratio arborist / ik_LM <= 1.0, and every target arborist reports
converged within 1e-12 m of the target (the error recomputed here from the forward kinematics).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from arborist.kinematics import Arm

TOL_M = 1e-12
REPEATS = 3
TARGET_RATIO = 1.0


def toolbox_arm(arm: Arm):
    """The arm as a Robotics Toolbox DHRobot from the description's DH table, or None."""
    try:
        import roboticstoolbox as rtb
    except ImportError:
        return None
    links = [
        rtb.RevoluteDH(
            d=joint.d_m,
            a=joint.a_m,
            alpha=joint.alpha_rad,
            offset=joint.theta_offset_rad,
            qlim=[lo, up],
        )
        for joint, lo, up in zip(arm.robot.joints, arm.lower_rad, arm.upper_rad, strict=True)
    ]
    return rtb.DHRobot(links, name=arm.robot.name)


def models_agree(arm: Arm, robot, rng: np.random.Generator) -> float:
    """Largest tool position difference (m) between the two models over random poses."""
    q = rng.uniform(arm.lower_rad, arm.upper_rad, (200, 3))
    return max(float(np.abs(robot.fkine(qi).t - arm.fk(qi)).max()) for qi in q)


def run(arm: Arm, robot, targets: np.ndarray, starts: np.ndarray) -> dict[str, list]:
    """Solve every target from its start with both solvers, interleaved; per-target figures."""
    mask = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    poses = []
    for p in targets:
        pose = np.eye(4)
        pose[:3, 3] = p
        poses.append(pose)
    tol_residual = 0.5 * TOL_M * TOL_M
    out: dict[str, list] = {k: [] for k in ("t_a", "t_r", "ok_a", "ok_r", "err_a", "err_r")}
    clock = time.perf_counter
    solve = arm.ik_numeric
    ik_lm = robot.ets().ik_LM if robot is not None else None
    for p, pose, q0 in zip(targets, poses, starts.copy(), strict=True):
        best_a = best_r = float("inf")
        for _ in range(REPEATS):  # the fastest of a few: a preempted call says nothing
            start = clock()
            mine = solve(p, q0)
            best_a = min(best_a, clock() - start)
            if ik_lm is None:
                continue
            start = clock()
            theirs = ik_lm(
                pose, q0=q0, ilimit=100, slimit=1, tol=tol_residual, mask=mask, joint_limits=True
            )
            best_r = min(best_r, clock() - start)
        out["t_a"].append(best_a)
        out["ok_a"].append(mine.converged)
        out["err_a"].append(float(np.linalg.norm(arm.fk(mine.q) - p)))
        if ik_lm is not None:
            out["t_r"].append(best_r)
            out["ok_r"].append(bool(theirs.success))
            out["err_r"].append(float(np.linalg.norm(arm.fk(theirs.q) - p)))
    return out


def report(label: str, r: dict[str, list], has_toolbox: bool) -> float | None:
    """Print one start set's figures; returns the mean-time ratio (None without the toolbox)."""
    n = len(r["t_a"])
    ok_a = np.array(r["ok_a"])
    err_a = np.array(r["err_a"])
    worst = err_a[ok_a].max() if ok_a.any() else float("nan")
    mean_a, med_a = statistics.fmean(r["t_a"]) * 1e6, statistics.median(r["t_a"]) * 1e6
    print(f"  from {label} ({n} targets):")
    print(
        f"    arborist ik_numeric  mean {mean_a:6.2f} µs  median {med_a:6.2f} µs   converged "
        f"{ok_a.mean() * 100:5.1f} %, worst converged error {worst:.1e} m"
    )
    bad = int((err_a[ok_a] > TOL_M).sum())
    if bad:
        print(f"    {bad} targets reported converged are further than {TOL_M:g} m: FAILS")
    if not has_toolbox:
        return None
    ok_r = np.array(r["ok_r"])
    err_r = np.array(r["err_r"])
    worst_r = err_r[ok_r].max() if ok_r.any() else float("nan")
    mean_r, med_r = statistics.fmean(r["t_r"]) * 1e6, statistics.median(r["t_r"]) * 1e6
    print(
        f"    toolbox ik_LM (C++)  mean {mean_r:6.2f} µs  median {med_r:6.2f} µs   converged "
        f"{ok_r.mean() * 100:5.1f} %, worst converged error {worst_r:.1e} m"
    )
    both = ok_a & ok_r
    print(
        f"    both converged on {both.mean() * 100:.1f} %; ratio arborist / ik_LM: mean "
        f"{mean_a / mean_r:.2f}, median {med_a / med_r:.2f}"
    )
    return mean_a / mean_r


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=10_000, help="random reachable targets")
    parser.add_argument("--short", action="store_true", help="300 targets: a smoke run")
    args = parser.parse_args()
    n = 300 if args.short else args.targets
    arm = Arm.default()
    robot = toolbox_arm(arm)
    rng = np.random.default_rng(7)
    targets = arm.fk(rng.uniform(arm.lower_rad, arm.upper_rad, (n, 3)))
    print(f"numeric IK, one target per call ({arm!r})")
    if robot is None:
        print("  roboticstoolbox-python not installed (pip install -e .[bench]): arborist only")
    else:
        import roboticstoolbox

        print(
            f"  Robotics Toolbox {roboticstoolbox.__version__}: the same arm from the DH table, "
            f"tool positions agree to {models_agree(arm, robot, rng):.1e} m"
        )
    ratios = []
    for label, starts in (
        ("home", np.broadcast_to(arm.home_rad, targets.shape)),
        ("random starts", rng.uniform(arm.lower_rad, arm.upper_rad, targets.shape)),
    ):
        r = run(arm, robot, targets, np.ascontiguousarray(starts))
        ratios.append(report(label, r, robot is not None))
        if any(e > TOL_M for e, ok in zip(r["err_a"], r["ok_a"], strict=True) if ok):
            sys.exit(1)
    if robot is not None:
        worst = max(ratios)
        verdict = "meets" if worst <= TARGET_RATIO else "MISSES"
        print(f"worst mean-time ratio {worst:.2f}: {verdict} the target <= {TARGET_RATIO}")


if __name__ == "__main__":
    main()
