"""Step metrics on synthetic responses whose rise time, overshoot and settling are known."""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from arborist.tuning.metrics import step_metrics

DT = 1e-4
T = np.arange(0.0, 3.0, DT)


def test_linear_ramp_rises_in_exactly_eight_tenths_of_its_length():
    ramp_s = 0.5
    q = np.clip(T / ramp_s, 0.0, 1.0)
    m = step_metrics(T, q, 0.0, 1.0)
    assert m.rise_time_s == pytest.approx(0.8 * ramp_s, abs=1e-9)
    assert m.overshoot_pct == 0.0
    assert m.peak_time_s is None
    # Inside the 2 % band once q >= 0.98, i.e. from t = 0.49 s on.
    assert m.settling_time_s == pytest.approx(0.98 * ramp_s, abs=DT)
    assert m.steady_state_error_rad == pytest.approx(0.0)


def test_first_order_response_rises_in_tau_ln9_and_settles_in_tau_ln50():
    tau = 0.12
    q = 1.0 - np.exp(-T / tau)
    m = step_metrics(T, q, 0.0, 1.0, min_band_rad=0.0)
    assert m.rise_time_s == pytest.approx(tau * math.log(9.0), abs=1e-6)
    assert m.settling_time_s == pytest.approx(tau * math.log(50.0), abs=DT)
    assert m.overshoot_pct == 0.0


@pytest.mark.parametrize("zeta", [0.2, 0.4, 0.6])
def test_second_order_overshoot_matches_the_textbook_formula(zeta):
    wn = 20.0
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    q = 1 - np.exp(-zeta * wn * T) * np.sin(wd * T + phi) / math.sqrt(1 - zeta**2)
    m = step_metrics(T, q, 0.0, 1.0)
    expected = 100.0 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert m.overshoot_pct == pytest.approx(expected, rel=1e-4)
    assert m.peak_time_s == pytest.approx(math.pi / wd, abs=DT)


def test_steady_state_error_is_signed_like_the_step():
    q = np.where(T > 0.1, 0.9, 0.0)  # stops 10 % short of a step of -1 from 1 to 0
    down = step_metrics(T, 1.0 - q, 1.0, 0.0, min_band_rad=0.0)
    assert down.steady_state_error_rad == pytest.approx(-0.1)
    assert down.settling_time_s is None
    up = step_metrics(T, q, 0.0, 1.0)
    assert up.steady_state_error_rad == pytest.approx(0.1)


def test_small_steps_use_the_absolute_band():
    step = 0.01  # rad: 2 % would be 0.2 mrad, below one encoder tick
    q = np.full_like(T, step + 0.004)
    m = step_metrics(T, q, 0.0, step)
    assert m.band_rad == 0.005
    assert m.settling_time_s == 0.0
    assert step_metrics(T, q, 0.0, step, min_band_rad=0.001).settling_time_s is None


def test_a_response_that_never_gets_there_has_no_rise_or_settling_time():
    q = 0.5 * (1.0 - np.exp(-T / 0.1))
    m = step_metrics(T, q, 0.0, 1.0)
    assert m.rise_time_s is None
    assert m.settling_time_s is None
    assert not m.settled


def test_samples_before_the_step_are_ignored():
    t = np.concatenate(([-0.2, -0.1], T))
    q = np.concatenate(([5.0, -5.0], np.clip(T / 0.5, 0.0, 1.0)))
    assert step_metrics(t, q, 0.0, 1.0) == step_metrics(T, np.clip(T / 0.5, 0, 1), 0.0, 1.0)


@pytest.mark.parametrize(
    ("t", "q", "start", "target", "match"),
    [
        ([0.0, 1.0], [0.0], 0.0, 1.0, "equal length"),
        ([0.0, 1.0], [0.0, math.nan], 0.0, 1.0, "finite"),
        ([0.0, 1.0], [0.0, 1.0], 1.0, 1.0, "zero"),
        ([0.0, 0.0, 1.0], [0.0, 0.5, 1.0], 0.0, 1.0, "increasing"),
        ([0.0], [0.0], 0.0, 1.0, "at least 2"),
        ([0.0, 1.0], [0.0, 1.0], math.inf, 1.0, "finite"),
    ],
)
def test_bad_input_is_refused(t, q, start, target, match):
    with pytest.raises(ValueError, match=match):
        step_metrics(np.array(t), np.array(q), start, target)


@given(
    start=st.floats(-2.0, 2.0),
    step=st.floats(0.05, 3.0) | st.floats(-3.0, -0.05),
    zeta=st.floats(0.15, 1.5),
)
def test_metrics_do_not_depend_on_where_the_step_starts_or_its_direction(start, step, zeta):
    wn = 15.0
    t = np.arange(0.0, 2.0, 1e-3)
    if zeta < 1:
        wd = wn * math.sqrt(1 - zeta**2)
        r = 1 - np.exp(-zeta * wn * t) * (
            np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
        )
    else:
        r = 1 - np.exp(-wn * t) * (1 + wn * t)  # critically damped shape
    reference = step_metrics(t, r, 0.0, 1.0, min_band_rad=0.0)
    m = step_metrics(t, start + step * r, start, start + step, min_band_rad=0.0)
    for a, b in (
        (m.rise_time_s, reference.rise_time_s),
        (m.settling_time_s, reference.settling_time_s),
    ):
        assert (a is None) == (b is None)
        if a is not None:
            assert a == pytest.approx(b, abs=2e-3)
    assert m.overshoot_pct == pytest.approx(reference.overshoot_pct, abs=1e-6)
    assert m.steady_state_error_rad == pytest.approx(
        step * reference.steady_state_error_rad, abs=1e-9
    )


@given(
    q=arrays(np.float64, st.integers(2, 60), elements=st.floats(-1e3, 1e3)),
    start=st.floats(-10, 10),
    target=st.floats(-10, 10),
)
def test_any_finite_record_gives_consistent_figures(q, start, target):
    assume(abs(target - start) > 1e-6)
    t = np.arange(q.size) * 0.01
    m = step_metrics(t, q, start, target)
    assert m.overshoot_pct >= 0.0
    assert m.rise_time_s is None or m.rise_time_s >= 0.0
    assert m.settling_time_s is None or t[0] <= m.settling_time_s <= t[-1]
    if m.settling_time_s is not None:
        assert abs(q[-1] - target) <= m.band_rad
    assert math.isfinite(m.steady_state_error_rad)
