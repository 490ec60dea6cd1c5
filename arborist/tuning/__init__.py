"""arborist.tuning: PID tuning from step responses (seed section 2.2.2).

    from arborist.drivers import connect
    from arborist.tuning import StepTest, run_step
    with connect("sim") as robot:
        response = run_step(robot, StepTest(joint=1, step_rad=0.35, payload_kg=0.1))
    print(response.metrics)        # rise time, overshoot %, settling time, steady-state error

`tune_schedule` searches gains per joint and payload class on the simulator; `write_schedule`
stores them in a robot description as its `gain_schedule`; skills call `apply_for_payload(robot,
mass_g)` to send the entry for a weighed object. The `arborist tune` command drives all of it.
"""

from arborist.tuning.autotune import (
    DEFAULT_BUDGET,
    Evaluation,
    JointTuning,
    ScheduleTuning,
    TuneTarget,
    evaluate,
    sim_factory,
    tune_joint,
    tune_schedule,
)
from arborist.tuning.metrics import StepMetrics, settling_band, step_metrics
from arborist.tuning.response import StepResponse, StepTest, joint_index, run_step
from arborist.tuning.schedule import (
    DEFAULT_CLASSES,
    GainScheduleError,
    PayloadClass,
    apply_for_payload,
    parse_classes,
    schedule_of,
    select_entry,
    write_schedule,
)

__all__ = [
    "DEFAULT_BUDGET",
    "DEFAULT_CLASSES",
    "Evaluation",
    "GainScheduleError",
    "JointTuning",
    "PayloadClass",
    "ScheduleTuning",
    "StepMetrics",
    "StepResponse",
    "StepTest",
    "TuneTarget",
    "apply_for_payload",
    "evaluate",
    "joint_index",
    "parse_classes",
    "run_step",
    "schedule_of",
    "select_entry",
    "settling_band",
    "sim_factory",
    "step_metrics",
    "tune_joint",
    "tune_schedule",
    "write_schedule",
]
