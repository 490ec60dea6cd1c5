"""Auto-tuning on the simulator finds gains with a stable response (the seed's target), quickly;
the seed's manual procedure (kp alone to 10-20 % overshoot, then ki, then kd) works on it too."""

import arborist._firmware  # noqa: F401  (pip install -e builds it; a missing build fails)
import numpy as np
import pytest

from arborist.robot import Gains, RobotDescription
from arborist.tuning import (
    PayloadClass,
    TuneTarget,
    evaluate,
    sim_factory,
    tune_joint,
    tune_schedule,
)
from arborist.tuning.autotune import _box, protocol_gain_limits
from arborist.tuning.metrics import StepMetrics

ROBOT = RobotDescription.default()


def test_auto_tune_on_the_shoulder_reaches_a_stable_response():
    target = TuneTarget()
    default = ROBOT.joints[1].gains
    start = Gains(24.0, 0.5, 0.02)  # stiff and underdamped: about 20 % overshoot
    tuning = tune_joint(sim_factory(), 1, PayloadClass("light", 100.0), start, default, target)
    low, high = target.overshoot_pct
    assert not tuning.initial.meets
    assert tuning.best.meets
    assert low <= tuning.best.metrics.overshoot_pct <= high
    assert tuning.best.metrics.settling_time_s <= target.settling_s
    assert tuning.best.cost < tuning.initial.cost
    assert len(tuning.evaluations) <= 24
    # The result is a real simulator outcome: re-running its gains gives the same figures.
    again, _ = evaluate(sim_factory(), 1, tuning.best.gains, 0.1, target)
    assert again.metrics == tuning.best.metrics


def test_a_schedule_keeps_untuned_joints_at_their_gains():
    classes = (PayloadClass("empty", 0.0), PayloadClass("heavy", 250.0))
    result = tune_schedule(ROBOT, sim_factory(), classes, joints=(2,), budget=6)
    assert [e.payload_class for e in result.entries] == ["empty", "heavy"]
    assert [e.max_payload_g for e in result.entries] == [0.0, 250.0]
    for entry in result.entries:
        assert entry.gains[:2] == (ROBOT.joints[0].gains, ROBOT.joints[1].gains)
    assert [t.joint for t in result.tunings] == [2, 2]
    assert all(len(t.evaluations) <= 6 for t in result.tunings)
    assert result.entries[1].gains[2] == result.tunings[1].best.gains


def test_the_search_stays_inside_its_box():
    tuning = tune_joint(
        sim_factory(), 0, PayloadClass("empty", 0.0), Gains(1e4, 1e4, 1e3), ROBOT.joints[0].gains,
        TuneTarget(), budget=5,
    )  # fmt: skip
    for evaluation in tuning.evaluations:
        assert evaluation.gains.kp <= 4.0 * ROBOT.joints[0].gains.kp + 1e-9
        assert evaluation.gains.kd <= 4.0 * ROBOT.joints[0].gains.kd + 1e-9


def _metrics(overshoot, settling, steady=0.0):
    return StepMetrics(0.05, overshoot, settling, steady, None, 0.007, 0.35)


def test_target_and_cost():
    target = TuneTarget(overshoot_pct=(10.0, 20.0), settling_s=0.3)
    assert target.meets(_metrics(15.0, 0.2))
    assert not target.meets(_metrics(25.0, 0.2))
    assert not target.meets(_metrics(15.0, 0.4))
    assert not target.meets(_metrics(15.0, None))
    assert not target.meets(_metrics(15.0, 0.2, steady=0.01))
    assert target.cost(_metrics(15.0, 0.15)) == pytest.approx(0.5)
    assert target.cost(_metrics(5.0, 0.15)) == pytest.approx(1.5)
    assert target.cost(_metrics(15.0, None)) > target.cost(_metrics(15.0, 0.9))


@pytest.mark.parametrize(
    "kwargs",
    [{"overshoot_pct": (20.0, 10.0)}, {"settling_s": 0.0}, {"step_rad": 0.0},
     {"settling_s": 2.0, "duration_s": 1.0}],
)  # fmt: skip
def test_bad_targets_are_refused(kwargs):
    with pytest.raises(ValueError):
        TuneTarget(**kwargs)


def test_budget_must_allow_one_run():
    gains = ROBOT.joints[0].gains
    with pytest.raises(ValueError, match="budget"):
        tune_joint(sim_factory(), 0, PayloadClass("empty", 0), gains, gains, TuneTarget(), 0)


def test_both_directions_judges_the_worse_step():
    gains = Gains(24.0, 0.5, 0.02)  # underdamped: gravity makes up and down differ
    one, up = evaluate(sim_factory(), 1, gains, 0.0, TuneTarget())
    both, responses = evaluate(sim_factory(), 1, gains, 0.0, TuneTarget(both_directions=True))
    assert len(up) == 1 and len(responses) == 2
    assert responses[1].test.step_rad == pytest.approx(-TuneTarget().step_rad)
    assert both.cost >= one.cost


def test_the_box_never_exceeds_what_the_pid_config_server_accepts():
    limits = protocol_gain_limits(1)
    assert limits.tolist() == [1000.0, 1000.0, 100.0]  # firmware/protocol/protocol.yaml
    low, high = _box(Gains(900.0, 900.0, 90.0), 1)
    assert (np.exp(high) <= limits + 1e-9).all()
    assert (low <= high).all()


def test_the_seeds_manual_procedure_works_on_the_simulator():
    """kp alone reaches 10-20 % overshoot; then ki removes the steady-state error; then kd
    gives a response that settles with less overshoot than kp alone."""
    from arborist.drivers.homing import connect_homed
    from arborist.tuning.procedure import walk

    with connect_homed("sim", poll_ms=2) as robot:
        result = walk(robot, 1)
    kp_only, with_ki, with_kd = (stage.chosen for stage in result.stages)
    assert kp_only.gains[1][1] == 0.0 and kp_only.gains[2][1] == 0.0
    assert 10.0 <= kp_only.metrics.overshoot_pct <= 20.0
    assert abs(with_ki.metrics.steady_state_error_rad) <= with_ki.metrics.band_rad
    assert with_kd.metrics.settled
    assert with_kd.metrics.overshoot_pct < kp_only.metrics.overshoot_pct
    assert result.gains is not None and result.gains.kd > 0
