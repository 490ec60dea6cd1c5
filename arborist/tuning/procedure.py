"""The seed's manual tuning procedure, walked step by step: kp alone, then ki, then kd.

1. kp alone (ki = kd = 0): raise kp until a small step overshoots by 10-20 % (a geometric climb
   from the description's kp, then bisection in log(kp) into the window);
2. add ki (kp kept): the smallest ki, climbing from kp / 4, that removes the steady-state error
   (inside the settling band) without the overshoot going past `max_overshoot_pct`;
3. add kd: the kd, climbing from kp / 200, whose response settles fastest with less overshoot
   than kp alone gave; it must settle within the record.

With the servo plant (back-EMF damping) this works as the seed describes: overshoot grows with
kp, ki trims the error that gravity and friction leave, kd damps the overshoot. Every try is kept
(`Stage.tries`), so `arborist tune --manual` can print and plot the walk.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from arborist.drivers import Robot
from arborist.robot import Gains
from arborist.tuning.response import StepResponse, StepTest, run_step

PROCEDURE_STEP_RAD = 0.1
"""A small step (rad): where the kp-only overshoot is a matter of kp, not of the drive clamp."""
KP_WINDOW_PCT = (10.0, 20.0)
MAX_TRIES = 12


@dataclass
class Stage:
    """One stage of the walk: its name, every response tried, and the one chosen (or None)."""

    name: str
    tries: list[StepResponse] = field(default_factory=list)
    chosen: StepResponse | None = None

    @property
    def gains(self) -> Gains | None:
        """The chosen response's gains for the stepped joint."""
        if self.chosen is None:
            return None
        j = self.chosen.joint
        return Gains(*(float(g[j]) for g in self.chosen.gains))


@dataclass
class Procedure:
    """The walk's three stages and the gains it ends with (None if a stage found nothing)."""

    joint: int
    stages: list[Stage]

    @property
    def gains(self) -> Gains | None:
        return self.stages[-1].gains if all(s.chosen for s in self.stages) else None


def walk(
    robot: Robot,
    joint: int,
    *,
    step_rad: float = PROCEDURE_STEP_RAD,
    duration_s: float = 1.5,
    max_overshoot_pct: float = 30.0,
    on_try: Callable[[str, StepResponse], None] | None = None,
) -> Procedure:
    """Walk the procedure on `robot`'s `joint` (see the module docstring)."""

    def step(stage: Stage, gains: Gains) -> StepResponse:
        test = StepTest(joint=joint, step_rad=step_rad, gains=gains, duration_s=duration_s)
        response = run_step(robot, test)
        stage.tries.append(response)
        if on_try is not None:
            on_try(stage.name, response)
        return response

    start_kp = max(robot.description.joints[joint].gains.kp, 1e-3) / 2.0
    kp_stage = Stage("kp alone")
    low, high = KP_WINDOW_PCT
    below, above = None, None
    kp = start_kp
    for _ in range(MAX_TRIES):
        overshoot = step(kp_stage, Gains(kp, 0.0, 0.0)).metrics.overshoot_pct
        if low <= overshoot <= high:
            kp_stage.chosen = kp_stage.tries[-1]
            break
        if overshoot < low:
            below = kp
        else:
            above = kp
        kp = math.sqrt(below * above) if below and above else kp * (1.6 if overshoot < low else 0.6)
    stages = [kp_stage]
    if kp_stage.chosen is None:
        return Procedure(joint, stages)
    kp = kp_stage.gains.kp
    kp_overshoot = kp_stage.chosen.metrics.overshoot_pct

    ki_stage = Stage("then ki")
    ki = kp / 4.0
    for _ in range(MAX_TRIES // 2):
        metrics = step(ki_stage, Gains(kp, ki, 0.0)).metrics
        if metrics.overshoot_pct > max_overshoot_pct:
            break
        if abs(metrics.steady_state_error_rad) <= metrics.band_rad:
            ki_stage.chosen = ki_stage.tries[-1]
            break
        ki *= 2.0
    stages.append(ki_stage)
    if ki_stage.chosen is None:
        return Procedure(joint, stages)
    ki = ki_stage.gains.ki

    kd_stage = Stage("then kd")
    kd = kp / 200.0
    best = None
    for _ in range(MAX_TRIES // 2):
        response = step(kd_stage, Gains(kp, ki, kd))
        metrics = response.metrics
        if metrics.settled and metrics.overshoot_pct < kp_overshoot:
            if best is None or metrics.settling_time_s < best.metrics.settling_time_s:
                best = response
            elif metrics.settling_time_s > best.metrics.settling_time_s:
                break  # past the best damping: slower again
        kd *= 2.0
    kd_stage.chosen = best
    stages.append(kd_stage)
    return Procedure(joint, stages)
