"""Auto-tuning on the firmware simulator: gains per joint and payload class from step responses.

The target follows the seed: the final gains give a stable response (settled within the target
time, little overshoot, no steady-state error; `TuneTarget`). The seed's 10-20 % overshoot is the
kp-only stage of its manual procedure, which `arborist.tuning.procedure` walks. The search is a
Nelder-Mead minimisation (scipy.optimize) over log(kp), log(ki), log(kd) inside a box around the
description's gains (servo command per rad: kp 1/rad, ki 1/(rad·s), kd s/rad), of a cost built
from the step metrics:

    cost = distance of the overshoot outside the target window, per 5 %
         + settling time / target settling time (unsettled: record length / target + 2)
         + |steady-state error| / settling band

on a small step of `TuneTarget.step_rad` (0.1 rad by default: a large step saturates the servo
and says little about the gains; signed, positive raises the shoulder). With `both_directions` a
candidate is judged by the worse of that step and its mirror (gravity helps one and hinders the
other). Each evaluation is one fresh simulated arm, homed at power-up, in simulated time, and the
number of evaluations per joint and class is capped by `budget`, so a whole schedule takes
seconds. A class's search starts from the previous class's result.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from arborist.drivers import CODEC, Robot
from arborist.drivers.homing import connect_homed
from arborist.robot import Gains, GainScheduleEntry, RobotDescription, builtin_robot_path
from arborist.tuning.metrics import StepMetrics
from arborist.tuning.procedure import PROCEDURE_STEP_RAD
from arborist.tuning.response import StepResponse, StepTest, run_step
from arborist.tuning.schedule import DEFAULT_CLASSES, PayloadClass, check_classes

DEFAULT_BUDGET = 24
BOX = (0.1, 4.0)
"""The search box, as factors of the description's gains (kp, ki, kd each)."""
GAIN_FLOOR = (1.0, 0.5, 0.02)
"""Lowest kp, ki, kd searched (1/rad, 1/(rad·s), s/rad), whatever the description says."""


@dataclass(frozen=True)
class TuneTarget:
    """What a tuned step response must show: overshoot window (%) and settling time (s).

    The default is the seed's goal for the final gains, a stable response: settled within
    0.3 s, at most 10 % overshoot, no steady-state error. (10-20 % is the kp-only stage of the
    manual procedure, arborist.tuning.procedure, not a target for the final gains.)
    """

    overshoot_pct: tuple[float, float] = (0.0, 10.0)
    settling_s: float = 0.3
    step_rad: float = PROCEDURE_STEP_RAD
    gravity_compensation: bool = True
    duration_s: float = 1.0
    both_directions: bool = False

    def __post_init__(self) -> None:
        low, high = self.overshoot_pct
        if not 0.0 <= low < high:
            raise ValueError(f"overshoot window must satisfy 0 <= low < high, got {low}, {high}")
        if not self.settling_s > 0:
            raise ValueError(f"settling time target must be > 0 s, got {self.settling_s}")
        if not (math.isfinite(self.step_rad) and self.step_rad != 0):
            raise ValueError(f"step must be a non-zero number of rad, got {self.step_rad}")
        if not self.duration_s > self.settling_s:
            raise ValueError(
                f"record length {self.duration_s} s must exceed the settling target "
                f"{self.settling_s} s"
            )

    def meets(self, metrics: StepMetrics) -> bool:
        """Overshoot inside the window, settled in time, steady-state error inside the band."""
        low, high = self.overshoot_pct
        return (
            low <= metrics.overshoot_pct <= high
            and metrics.settling_time_s is not None
            and metrics.settling_time_s <= self.settling_s
            and abs(metrics.steady_state_error_rad) <= metrics.band_rad
        )

    def cost(self, metrics: StepMetrics) -> float:
        """The scalar the search minimises (see the module doc); 0 is not reachable."""
        low, high = self.overshoot_pct
        over = metrics.overshoot_pct
        overshoot = (max(0.0, low - over) + max(0.0, over - high)) / 5.0
        if metrics.settling_time_s is None:
            settling = self.duration_s / self.settling_s + 2.0
        else:
            settling = metrics.settling_time_s / self.settling_s
        steady = abs(metrics.steady_state_error_rad) / metrics.band_rad
        return overshoot + settling + steady


@dataclass(frozen=True)
class Evaluation:
    """One candidate: its gains, the metrics of its (worse) step, that step's cost, and whether
    every step met the target."""

    gains: Gains
    metrics: StepMetrics
    cost: float
    meets: bool


@dataclass
class JointTuning:
    """The outcome of tuning one joint for one payload class."""

    joint: int
    payload_class: PayloadClass
    best: Evaluation
    initial: Evaluation
    evaluations: list[Evaluation] = field(default_factory=list)


RobotFactory = Callable[[], Robot]


def sim_factory(description: RobotDescription | None = None, seed: int = 0) -> RobotFactory:
    """Fresh simulator connections for `description` (None: the built-in arm), 2 ms polling."""
    builtin = builtin_robot_path().resolve()
    if description is not None and Path(description.source).resolve() == builtin:
        description = None  # the simulator's own built-in copy of the shipped arm

    def make() -> Robot:
        return connect_homed("sim", robot=description, seed=seed, poll_ms=2)

    return make


def evaluate(
    factory: RobotFactory, joint: int, gains: Gains, payload_kg: float, target: TuneTarget
) -> tuple[Evaluation, list[StepResponse]]:
    """Step `joint` from home with `gains` (and back, with both_directions); the worse step
    decides the cost."""
    responses = []
    for sign in (1.0, -1.0) if target.both_directions else (1.0,):
        test = StepTest(
            joint=joint,
            step_rad=sign * target.step_rad,
            gains=gains,
            gravity_compensation=target.gravity_compensation,
            payload_kg=payload_kg,
            duration_s=target.duration_s,
        )
        with factory() as robot:
            responses.append(run_step(robot, test))
    costs = [target.cost(r.metrics) for r in responses]
    worst = int(np.argmax(costs))
    metrics = responses[worst].metrics
    meets = all(target.meets(r.metrics) for r in responses)
    return Evaluation(gains, metrics, costs[worst], meets), responses


def protocol_gain_limits(joint: int) -> np.ndarray:
    """The largest kp, ki, kd the PID config server accepts for `joint` (from the protocol spec)."""
    fields = {f.name: f for f in CODEC.spec.servers["pid_config"].request}
    limits = [fields[f"{name}[{joint}]"].maximum for name in ("kp", "ki", "kd")]
    return np.array([math.inf if m is None else m for m in limits])


def _box(default: Gains, joint: int) -> tuple[np.ndarray, np.ndarray]:
    """log-gain bounds: BOX around the defaults, no lower than GAIN_FLOOR, no higher than the
    protocol accepts."""
    centre = np.array([default.kp, default.ki, default.kd])
    floor = np.array(GAIN_FLOOR)
    ceiling = protocol_gain_limits(joint)
    low = np.minimum(np.maximum(centre * BOX[0], floor), ceiling)
    high = np.minimum(np.maximum(centre * BOX[1], floor * 10.0), ceiling)
    return np.log(low), np.log(high)


def tune_joint(
    factory: RobotFactory,
    joint: int,
    payload_class: PayloadClass,
    start: Gains,
    box_centre: Gains,
    target: TuneTarget,
    budget: int = DEFAULT_BUDGET,
) -> JointTuning:
    """Search gains for `joint` holding `payload_class`'s heaviest mass, from `start`.

    At most `budget` candidates are simulated; the best by cost is kept (candidates that meet the
    target are preferred). Gains stay inside the box around `box_centre` (see BOX, GAIN_FLOOR).
    """
    from scipy.optimize import minimize  # here, so `import arborist.tuning` stays light

    if budget < 1:
        raise ValueError(f"budget must be >= 1 evaluation, got {budget}")
    low, high = _box(box_centre, joint)
    payload_kg = payload_class.max_payload_g / 1000.0
    evaluations: list[Evaluation] = []

    def to_gains(x: np.ndarray) -> Gains:
        kp, ki, kd = np.exp(np.clip(x, low, high))
        return Gains(float(kp), float(ki), float(kd))

    seen: dict[Gains, Evaluation] = {}

    def objective(x: np.ndarray) -> float:
        gains = to_gains(x)
        evaluation = seen.get(gains)  # points clipped onto the same box corner run once
        if evaluation is None:
            if len(evaluations) >= budget:
                raise _BudgetSpentError
            evaluation, _ = evaluate(factory, joint, gains, payload_kg, target)
            evaluations.append(evaluation)
            seen[gains] = evaluation
        # Leaving the box costs extra, so the simplex turns back instead of sliding along a wall.
        outside = float(np.sum(np.maximum(low - x, 0.0) + np.maximum(x - high, 0.0)))
        return evaluation.cost + 10.0 * outside

    x0 = np.clip(np.log([start.kp, start.ki, start.kd]), low, high)
    # The first simplex spans a factor of 2 on each gain: the response changes visibly.
    simplex = np.vstack(
        [x0, *(x0 + math.log(2.0) * np.eye(3)[k] * _away(x0, high, k) for k in range(3))]
    )
    try:
        minimize(
            objective,
            x0,
            method="Nelder-Mead",
            options={"initial_simplex": simplex, "maxfev": budget, "xatol": 0.02, "fatol": 0.01},
        )
    except _BudgetSpentError:
        pass
    best = min(evaluations, key=lambda e: (not e.meets, e.cost))
    return JointTuning(joint, payload_class, best, evaluations[0], evaluations)


def _away(x0: np.ndarray, high: np.ndarray, k: int) -> float:
    """+1 to step a gain up for the first simplex, -1 if that would leave the box."""
    return 1.0 if x0[k] + math.log(2.0) <= high[k] else -1.0


class _BudgetSpentError(Exception):
    """Raised inside the objective to stop the search at its evaluation budget."""


@dataclass
class ScheduleTuning:
    """A whole tuned schedule: one entry per payload class, and every joint's search."""

    entries: list[GainScheduleEntry]
    tunings: list[JointTuning]

    @property
    def all_met(self) -> bool:
        """Whether every joint of every class met the target."""
        return all(t.best.meets for t in self.tunings)


def tune_schedule(
    description: RobotDescription,
    factory: RobotFactory,
    classes: tuple[PayloadClass, ...] = DEFAULT_CLASSES,
    joints: tuple[int, ...] | None = None,
    target: TuneTarget | None = None,
    budget: int = DEFAULT_BUDGET,
    progress: Callable[[JointTuning], None] | None = None,
) -> ScheduleTuning:
    """Tune `joints` (default all) for every payload class; untuned joints keep their gains.

    Returns the schedule entries (classes in order) and each search; `progress` is called after
    each joint's search.
    """
    check_classes(classes)
    target = target or TuneTarget()
    joints = tuple(range(len(description.joints))) if joints is None else joints
    defaults = [j.gains for j in description.joints]
    starts = list(defaults)
    entries: list[GainScheduleEntry] = []
    tunings: list[JointTuning] = []
    for payload_class in classes:
        gains = list(defaults)
        for joint in joints:
            tuning = tune_joint(
                factory, joint, payload_class, starts[joint], defaults[joint], target, budget
            )
            tunings.append(tuning)
            gains[joint] = starts[joint] = tuning.best.gains
            if progress is not None:
                progress(tuning)
        entries.append(
            GainScheduleEntry(payload_class.name, payload_class.max_payload_g, tuple(gains))
        )
    return ScheduleTuning(entries, tunings)
