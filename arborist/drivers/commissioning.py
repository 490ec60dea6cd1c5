"""`arborist device check`: the commissioning check of an arm, one pass/fail row per concern.

Rows, in order (a row that cannot run after an earlier failure is skipped, never guessed):

- link: the board answers; the round-trip time of status exchanges (min / median / p99);
- calibration: the home offsets are valid (a simulated arm is homed at its power-up pose);
- load cells: the noise of each cell at rest is near the description's noise_counts;
- encoders: at rest every reading is steady (noise in ticks) with no encoder fault, and a small
  commanded move changes it;
- polarity: each joint moves the way it is commanded; a joint that moves the other way is stopped
  at once and the description lines to change are named;
- limits: each joint reaches a pose near each of its limits (poses that would put the tool into
  the table are left out);
- watchdog: a silent host gets the arm held (watchdog_hold) in place, and a setpoint releases it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from arborist.drivers.base import Robot
from arborist.drivers.errors import DeviceError
from arborist.drivers.moves import MoveError, move_to

PASS, FAIL, SKIP = "pass", "FAIL", "skip"
STEP_RAD = math.radians(5.0)
"""The small move each joint makes for the encoder and polarity rows."""
WRONG_WAY_RAD = math.radians(1.0)
"""A joint that moves this far against its command is stopped and reported reversed."""
MOVED_TICKS = 2.0
"""A commanded move that changes the reading less than this means a stuck encoder."""
ENCODER_NOISE_TICKS = 1.0
"""Largest standard deviation of a joint's reading at rest (ticks)."""
LOAD_CELL_NOISE_FACTOR = 3.0
"""A load cell noisier than this many times its description's noise_counts fails."""
LIMIT_MARGIN_RAD = math.radians(5.0)
TABLE_CLEARANCE_M = 0.03
RTT_P99_MS = 10.0
"""The round trip a 400 Hz control loop can live with, at the 99th percentile."""


@dataclass
class Row:
    """One line of the check: its name, pass / FAIL / skip and what was seen."""

    name: str
    result: str = PASS
    detail: str = ""
    data: dict = field(default_factory=dict)

    def fail(self, detail: str) -> Row:
        self.result, self.detail = FAIL, detail
        return self

    def skip(self, detail: str) -> Row:
        self.result, self.detail = SKIP, detail
        return self


def _line_of(robot: Robot, joint: int, key: str) -> str:
    """'file:line' of a joint's field in the description (for 'change this line')."""
    from arborist.yamlsource import load_yaml

    try:
        _, locations = load_yaml(robot.description.source)
    except (OSError, ValueError):
        return robot.description.source
    mark = locations.of(("joints", joint, key))
    return f"{mark.file}:{mark.line}"


def check_link(robot: Robot, exchanges: int = 200) -> Row:
    """Round trips of status exchanges, ms (on the lockstep simulator: the host's own cost)."""
    rtt = []
    for _ in range(exchanges):
        start = time.perf_counter()
        robot.link.request(robot._poll, state=True)
        rtt.append((time.perf_counter() - start) * 1000.0)
    values = np.array(rtt)
    stats = {
        "min_ms": float(values.min()),
        "median_ms": float(np.median(values)),
        "p99_ms": float(np.percentile(values, 99)),
    }
    # Bins from min to p99 (slower outliers counted in the last bin): the shape, not one spike.
    counts, edges = np.histogram(np.minimum(values, stats["p99_ms"]), bins=8)
    bars = "".join(" ▁▂▃▄▅▆▇█"[int(np.ceil(8 * c / counts.max()))] for c in counts)
    row = Row("link", detail=(
        f"serial {robot.serial or '?'}; round trip min {stats['min_ms']:.3f} / median "
        f"{stats['median_ms']:.3f} / p99 {stats['p99_ms']:.3f} ms over {exchanges}, "
        f"histogram {edges[0]:.3f} |{bars}| {edges[-1]:.3f}+ ms"
    ), data={**stats, "histogram": counts.tolist(), "edges_ms": edges.tolist()})  # fmt: skip
    if stats["p99_ms"] > RTT_P99_MS:
        row.fail(row.detail + f" (p99 above {RTT_P99_MS:g} ms: a slow link or a busy host)")
    return row


def check_calibration(robot: Robot) -> Row:
    """The arm is calibrated; a simulated one is homed at its power-up pose first."""
    from arborist.drivers.homing import calibrate_arm

    row = Row("calibration")
    if robot.status().calibrated:
        row.detail = "home offsets valid"
        return row
    if robot.kind == "hid":
        return row.fail("not calibrated: run `arborist calibrate arm --device hid` first")
    calibrate_arm(robot, store=False)
    row.detail = "homed at the power-up pose (not stored)"
    return row


def _rest(robot: Robot, seconds: float) -> tuple[np.ndarray, np.ndarray, bool]:
    """Readings at rest: q (rad) and raw load-cell counts per sample, any encoder fault seen."""
    q, counts, fault = [], [], False
    end = robot.now() + seconds
    while robot.now() < end:
        status = robot.status()
        q.append(status.q)
        counts.append(robot.units.nm_to_counts(status.torque))
        fault = fault or any(status.encoder_fault)
        robot.sleep(0.005)
    return np.array(q), np.array(counts), fault


def _step_joint(robot: Robot, start: np.ndarray, joint: int) -> tuple[float, int | None]:
    """Command joint `joint` STEP_RAD away from its nearer limit, the others to hold `start`;
    (its reading's change along the command, rad; the joint that ran the wrong way and was
    stopped, or None). A setpoint enables every drive, so every joint is watched."""
    description = robot.description.joints[joint]
    room_up = description.upper_rad - start[joint]
    sign = 1.0 if room_up >= start[joint] - description.lower_rad else -1.0
    target = start.copy()
    target[joint] += sign * STEP_RAD
    robot.move_joints(target)
    end = robot.now() + 0.6
    moved = 0.0
    while robot.now() < end:
        robot.sleep(0.005)
        q = robot.status().q
        moved = float(q[joint] - start[joint]) * sign
        away = np.abs(q - start)
        away[joint] = -moved
        worst = int(np.argmax(away))
        if away[worst] > WRONG_WAY_RAD:
            robot.disable()  # running away: every drive to stop, now
            return moved, worst
    return moved, None


def check_motion(robot: Robot, start: np.ndarray) -> tuple[Row, Row]:
    """The encoders and polarity rows, from one small move of each joint at `start`."""
    encoders, polarity = Row("encoders"), Row("polarity")
    q, _, fault = _rest(robot, 0.5)
    noise = robot.units.rad_to_ticks(q.std(axis=0))
    encoders.data["noise_ticks"] = noise.round(3).tolist()
    problems, wrong, notes = [], [], []
    if fault:
        problems.append("an encoder reported a fault (parity, alarm or error flag) at rest")
    for j, sigma in enumerate(noise):
        if sigma > ENCODER_NOISE_TICKS:
            problems.append(f"joint {j} reading jitters {sigma:.1f} ticks at rest")
    for j, joint in enumerate(robot.description.joints):
        moved, runaway = _step_joint(robot, start, j)
        if runaway is not None:
            bad = robot.description.joints[runaway]
            drift = robot.status().q[runaway] - start[runaway]
            wrong.append(
                f"joint {runaway} '{bad.name}' ran {math.degrees(abs(drift)):.1f} deg the wrong "
                f"way and was stopped: flip motor_polarity "
                f"({_line_of(robot, runaway, 'motor_polarity')}) or encoder_polarity "
                f"({_line_of(robot, runaway, 'encoder_polarity')}) to {-bad.motor_polarity}"
            )
            polarity.data["reversed_joint"] = runaway
            break
        ticks = robot.units.rad_to_ticks(abs(moved))
        if ticks < MOVED_TICKS:
            problems.append(
                f"joint {j} '{joint.name}' reading changed {ticks:.1f} ticks for a "
                f"{math.degrees(STEP_RAD):g} deg command: encoder stuck (or the joint blocked)"
            )
            notes.append(f"joint {j} not judged")
        robot.move_joints(start)
        robot.sleep(0.2)
    encoders.detail = f"noise {noise.round(2).tolist()} ticks at rest"
    if problems:
        encoders.fail("; ".join(problems))
    if wrong:
        polarity.fail("; ".join(wrong))
    else:
        polarity.detail = "every joint moves the way it is commanded" + (
            f" ({', '.join(notes)})" if notes else ""
        )
    return encoders, polarity


def check_limits(robot: Robot, start: np.ndarray) -> Row:
    """Each joint to LIMIT_MARGIN_RAD inside each limit, one at a time from `start`."""
    from arborist.kinematics import Arm

    arm, row, reached, left_out = Arm(robot.description), Row("limits"), [], []
    for j, joint in enumerate(robot.description.joints):
        for end in (joint.lower_rad + LIMIT_MARGIN_RAD, joint.upper_rad - LIMIT_MARGIN_RAD):
            pose = start.copy()
            pose[j] = end
            if float(np.asarray(arm.fk(pose)).reshape(3)[2]) < TABLE_CLEARANCE_M:
                left_out.append(f"{joint.name} {math.degrees(end):.0f} deg")
                continue
            try:
                move_to(robot, pose, speed=0.4)
            except MoveError as error:
                move_to(robot, start)
                return row.fail(f"{joint.name} toward {math.degrees(end):.0f} deg: {error}")
            reached.append(f"{joint.name} {math.degrees(end):.0f} deg")
        move_to(robot, start)
    row.detail = f"reached {', '.join(reached)}" + (
        f"; left out (tool into the table): {', '.join(left_out)}" if left_out else ""
    )
    return row


def check_load_cells(robot: Robot) -> Row:
    """Per-sample noise of each load cell at rest against its description's noise_counts."""
    _, counts, _ = _rest(robot, 1.0)
    samples = int(robot.settings["load_cell_samples"])
    noise = counts.std(axis=0) * math.sqrt(samples)
    row = Row("load cells", data={"noise_counts": noise.round(2).tolist()})
    row.detail = f"noise {noise.round(1).tolist()} counts per sample"
    bad = []
    for j, joint in enumerate(robot.description.joints):
        allowed = LOAD_CELL_NOISE_FACTOR * joint.load_cell.noise_counts
        if noise[j] > allowed:
            bad.append(f"{joint.name} {noise[j]:.1f} counts (description {allowed:.1f} at most)")
        mean = counts[:, j].mean()
        if not 5.0 < mean < 4090.0:
            bad.append(f"{joint.name} reads {mean:.0f} counts: the ADC is at its rail")
    if bad:
        row.fail("noisy or dead: " + "; ".join(bad) + " (check the amplifier and its wiring)")
    return row


def check_watchdog(robot: Robot, start: np.ndarray) -> Row:
    """A silent host: the board holds the arm (watchdog_hold) in place; a setpoint releases it."""
    row = Row("watchdog")
    if not hasattr(robot, "go_silent"):
        return row.skip("the mock device has no watchdog")
    watchdog_s = robot.settings["watchdog_ms"] / 1000.0
    robot.move_joints(start)
    robot.sleep(0.2)
    before = robot.status().q
    robot.go_silent(3 * watchdog_s)
    held = robot.status()
    drift = float(np.abs(held.q - before).max())
    robot.move_joints(start)
    robot.sleep(0.05)
    released = not robot.status().watchdog_hold
    row.detail = (f"silent {3 * watchdog_s:.2f} s: held={held.watchdog_hold}, drift "
                  f"{math.degrees(drift):.2f} deg, released by a setpoint={released}")  # fmt: skip
    if not (held.watchdog_hold and released and drift < math.radians(2.0)):
        row.fail(row.detail)
    return row


def run_check(
    connect: Callable[[], Robot], *, limits: bool = True, report: Callable[[Row], None] = print
) -> list[Row]:
    """Connect and run every row in order, passing each to `report` as it ends; the rows."""
    rows: list[Row] = []

    def add(row: Row) -> None:
        rows.append(row)
        report(row)

    names = ["calibration", "load cells", "encoders", "polarity", "limits", "watchdog"]
    try:
        robot = connect()
    except DeviceError as error:
        add(Row("link").fail(f"no answer: {error}"))
        for name in names:
            add(Row(name).skip("no link"))
        return rows
    current = ["link"]

    def run(name: str, check: Callable[[], Row]) -> Row:
        current[0] = name
        row = check()
        add(row)
        return row

    with robot:
        try:
            run("link", lambda: check_link(robot))
            if run("calibration", lambda: check_calibration(robot)).result == FAIL:
                for name in names[1:]:
                    add(Row(name).skip("needs a calibrated arm"))
                return rows
            # At rest first (the load cells), then small moves where the arm stands: a reversed
            # joint must not be sent far.
            run("load cells", lambda: check_load_cells(robot))
            current[0] = "encoders"
            here = np.clip(robot.status().q, robot.description.lower_rad,
                           robot.description.upper_rad)  # fmt: skip
            encoders, polarity = check_motion(robot, here)
            start = np.asarray(robot.description.home_rad, dtype=float)
            add(encoders)
            add(polarity)
            moving = encoders.result != FAIL and polarity.result != FAIL
            if not moving:
                robot.disable()
                add(Row("limits").skip("needs every joint moving the right way"))
            elif limits:
                current[0] = "limits"
                move_to(robot, start)
                run("limits", lambda: check_limits(robot, start))
            else:
                add(Row("limits").skip("--no-limits"))
            if moving:
                current[0] = "watchdog"
                move_to(robot, start)
                run("watchdog", lambda: check_watchdog(robot, start))
            else:
                add(Row("watchdog").skip("needs every joint moving the right way"))
        except (DeviceError, MoveError) as error:
            add(Row(current[0]).fail(f"stopped: {error}"))
            robot.stop()
    return rows
