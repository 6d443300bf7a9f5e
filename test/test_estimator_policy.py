"""StateEstimator's stepping policy, without ROS: start, restart, gap prediction, stale stamps."""
import math

import numpy as np
import pytest

from brachiation_estimator import (EstimatorConfig, FilterConfig, FilterConfigError, FilterHealth,
                                   HInfinityKalmanFilter, RejectReason, StateEstimator,
                                   StepEvent)
from brachiation_model import RobotParams, equilibrium_torque, rk4_step
from conftest import hinf_update_condition, roundoff_bound

SETPOINT_1 = np.array([math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5])
U_HOLD = equilibrium_torque(SETPOINT_1, RobotParams())
DT = 1e-3  # s: the nominal period of these tests (rate 1 kHz, the paper's; the nodes' is 500 Hz)


def config_1khz(**settings) -> EstimatorConfig:
    """The estimator's configuration at ``rate = 1 / DT`` (the stamps below are on that grid)."""
    return EstimatorConfig(**{'rate': 1.0 / DT, 'filter': FilterConfig.paper(), **settings})


def _trajectory(n, dt=DT, kick=0.2):
    """Plant states every ``dt`` from near setpoint 1, holding torque (the robot swings)."""
    x = np.zeros(6)
    x[0::2] = SETPOINT_1 + kick
    xs = [x]
    for _ in range(n - 1):
        x = rk4_step(x, U_HOLD, dt, RobotParams(), substeps=4)
        xs.append(x)
    return np.array(xs)


def _rel(a, b):
    """Relative Frobenius difference."""
    return np.linalg.norm(np.subtract(a, b)) / np.linalg.norm(b)


def _update_tolerance(filt):
    """Round-off bound for two factorizations of the same recursion at ``filt``'s prior P."""
    cfg = filt.config
    return roundoff_bound(hinf_update_condition(filt.P, cfg.R, W=cfg.W, theta=cfg.theta))


def test_first_measurement_starts_at_the_measured_angles_and_updates():
    estimator = StateEstimator(config_1khz())
    y = SETPOINT_1 + 0.01
    step = estimator.advance(0.5, y, U_HOLD)
    assert step.event is StepEvent.STARTED and step.accepted and step.predictions == 0
    assert step.health == FilterHealth.OK
    np.testing.assert_allclose(step.innovation, 0.0, atol=0.0)     # started at y itself
    np.testing.assert_allclose(step.x[0::2], y, atol=1e-12)
    np.testing.assert_array_equal(step.x[1::2], 0.0)
    assert estimator.last_stamp == 0.5
    # the same as a filter started by hand at y and updated with y
    flt = HInfinityKalmanFilter(FilterConfig.paper())
    x0 = np.zeros(6)
    x0[0::2] = y
    flt.reset(x0)
    flt.update(y)
    np.testing.assert_array_equal(step.x, flt.x)
    np.testing.assert_array_equal(step.P, flt.P)


def test_first_measurement_can_start_at_x0():
    estimator = StateEstimator(config_1khz(init_from_first_measurement=False))
    step = estimator.advance(0.0, SETPOINT_1, U_HOLD)
    flt = HInfinityKalmanFilter(FilterConfig.paper())
    flt.update(SETPOINT_1)
    np.testing.assert_array_equal(step.x, flt.x)


def test_gap_longer_than_max_gap_restarts():
    estimator = StateEstimator(config_1khz(max_gap=0.5))
    estimator.advance(0.0, SETPOINT_1, U_HOLD)
    estimator.advance(0.001, SETPOINT_1, U_HOLD)
    moved = SETPOINT_1 + 0.3
    step = estimator.advance(0.502, moved, U_HOLD)             # gap 0.501 s > 0.5 s
    assert step.event is StepEvent.RESTARTED and step.predictions == 0
    np.testing.assert_allclose(step.x[0::2], moved, atol=1e-12)
    np.testing.assert_array_equal(step.x[1::2], 0.0)
    step = estimator.advance(1.001, moved, U_HOLD)             # gap 0.499 s: predicted
    assert step.event is StepEvent.UPDATED and step.predictions == 499


@pytest.mark.parametrize('k', [1, 2, 7])
def test_gap_of_k_periods_is_k_single_predictions(k):
    xs = _trajectory(3 + k)
    u = U_HOLD + [1.0, -0.5]
    estimator = StateEstimator(config_1khz())
    for i in range(3):
        estimator.advance(i * DT, xs[i, 0::2], u)
    reference = HInfinityKalmanFilter(estimator.config.filter)
    reference.reset(estimator.filter.x, estimator.filter.P)
    t_next = (2 + k) * DT
    step = estimator.advance(t_next, xs[2 + k, 0::2], u)
    assert step.event is StepEvent.UPDATED and step.predictions == k
    for _ in range(k):
        reference.predict(u, (t_next - 2 * DT) / k)
    tol = _update_tolerance(reference)
    reference.update(xs[2 + k, 0::2])
    # equal up to rounding: the estimator predicts from its cached factor of P, the reference
    # (reset from P) from a Cholesky factor of it: two factorizations, so the round-off bound
    assert _rel(step.x, reference.x) < tol and _rel(step.P, reference.P) < tol
    assert step.health == FilterHealth.OK


def test_split_gap_equals_k_single_period_steps():
    """Predicting 3 periods at once equals three 1-period predictions with no update between."""
    xs = _trajectory(6)
    a, b = StateEstimator(config_1khz()), HInfinityKalmanFilter(FilterConfig.paper())
    a.advance(0.0, xs[0, 0::2], U_HOLD)
    b.reset(a.filter.x, a.filter.P)
    step = a.advance(3 * DT, xs[3, 0::2], U_HOLD)
    for _ in range(3):
        b.predict(U_HOLD, DT)
    tol = _update_tolerance(b)
    b.update(xs[3, 0::2])
    assert _rel(step.x, b.x) < tol and _rel(step.P, b.P) < tol   # two factorizations of P


def test_duplicate_and_older_stamps_are_ignored_and_counted():
    xs = _trajectory(4)
    estimator = StateEstimator(config_1khz())
    estimator.advance(0.0, xs[0, 0::2], U_HOLD)
    estimator.advance(DT, xs[1, 0::2], U_HOLD)
    x, P = estimator.filter.x.copy(), estimator.filter.P.copy()
    again = estimator.advance(DT, xs[1, 0::2] + 0.1, U_HOLD)
    older = estimator.advance(0.5 * DT, xs[1, 0::2], U_HOLD)
    for step, reason in ((again, RejectReason.DUPLICATE_STAMP),
                         (older, RejectReason.STAMP_BEFORE_LAST)):
        assert step.event is StepEvent.REJECTED and not step.accepted
        assert step.rejected is reason
        assert estimator.rejections[reason] == 1
    np.testing.assert_array_equal(estimator.filter.x, x)
    np.testing.assert_array_equal(estimator.filter.P, P)
    assert estimator.last_stamp == DT
    assert estimator.advance(2 * DT, xs[2, 0::2], U_HOLD).predictions == 1


def test_missing_measurement_predicts_only():
    estimator = StateEstimator(config_1khz())
    estimator.advance(0.0, SETPOINT_1, U_HOLD)
    step = estimator.advance(DT, np.array([math.nan, 0.0, 0.0]), U_HOLD)
    assert step.health == FilterHealth.NO_MEASUREMENT and step.innovation is None
    assert estimator.advance(2 * DT, SETPOINT_1, U_HOLD).health == FilterHealth.OK


def test_reset_starts_again_at_the_next_measurement():
    estimator = StateEstimator(config_1khz())
    estimator.advance(10.0, SETPOINT_1, U_HOLD)
    estimator.reset()
    assert estimator.last_stamp is None
    step = estimator.advance(1.0, SETPOINT_1 + 0.1, U_HOLD)     # earlier stamp: fine after reset
    assert step.event is StepEvent.STARTED


@pytest.mark.parametrize('field, value', [('rate', 0.0), ('max_gap', -1.0), ('rate', math.inf),
                                          ('init_from_first_measurement', 1),
                                          ('filter', {'theta': 1.0})])
def test_bad_estimator_config_names_the_field(field, value):
    with pytest.raises(FilterConfigError, match=field):
        config_1khz(**{field: value})


# --------------------------------------------------------------------------- hostile inputs
def _running(n=50, config=None):
    """An estimator fed ``n`` clean samples of a swinging robot; returns it and the trajectory."""
    xs = _trajectory(n + 40)
    estimator = StateEstimator(config_1khz() if config is None else config)
    for k in range(n):
        step = estimator.advance(k * DT, xs[k, 0::2], U_HOLD)
        assert step.accepted and step.health == FilterHealth.OK
    return estimator, xs


def _unchanged(estimator, before):
    x, P, stamp = before
    np.testing.assert_array_equal(estimator.filter.x, x)
    np.testing.assert_array_equal(estimator.filter.P, P)
    assert estimator.last_stamp == stamp


def _state(estimator):
    return estimator.filter.x.copy(), estimator.filter.P.copy(), estimator.last_stamp


@pytest.mark.parametrize('bad', [1e306, -1e306, 1e200, 1.5e5])
def test_out_of_range_angles_are_rejected_without_changing_anything(bad):
    estimator, xs = _running()
    before = _state(estimator)
    y = xs[50, 0::2].copy()
    y[1] = bad
    step = estimator.advance(50 * DT, y, U_HOLD)
    assert step.event is StepEvent.REJECTED and step.rejected is RejectReason.OUT_OF_RANGE
    assert step.health == FilterHealth.NO_MEASUREMENT
    assert estimator.rejections[RejectReason.OUT_OF_RANGE] == 1
    _unchanged(estimator, before)
    # the next good measurement (two periods later) is used normally
    step = estimator.advance(51 * DT, xs[51, 0::2], U_HOLD)
    assert step.health == FilterHealth.OK and step.predictions == 2
    assert np.abs(step.x[1::2] - xs[51, 1::2]).max() < 0.05


@pytest.mark.parametrize('glitch', [3.0, -1000.0])       # 3 rad in 1 ms is not physical either
def test_a_wild_glitch_is_gated_and_leaves_the_estimate_alone(glitch):
    estimator, xs = _running()
    before = _state(estimator)
    y = xs[50, 0::2] + [0.0, glitch, 0.0]
    step = estimator.advance(50 * DT, y, U_HOLD)
    assert step.rejected is RejectReason.INNOVATION_GATE
    assert step.distance > estimator.config.gate
    np.testing.assert_allclose(step.innovation[1], glitch, atol=0.01)
    _unchanged(estimator, before)
    step = estimator.advance(51 * DT, xs[51, 0::2], U_HOLD)
    assert step.health == FilterHealth.OK and np.abs(step.x[1::2]).max() < 5.0


def test_a_robot_that_has_wound_up_many_turns_is_still_tracked():
    """Unwrapped angles of a link that spun 100 turns are valid (the model is 2 pi-periodic)."""
    turns = 2.0 * math.pi * np.array([100.0, -100.0, 300.0])
    xs = _trajectory(200)
    estimator = StateEstimator(config_1khz())
    for k in range(200):
        step = estimator.advance(k * DT, xs[k, 0::2] + turns, U_HOLD)
        assert step.accepted and step.health == FilterHealth.OK, (k, step.event)
    np.testing.assert_allclose(step.x[1::2], xs[-1, 1::2], atol=1e-3)


def test_consecutive_gated_measurements_restart_the_filter():
    estimator, xs = _running()
    count = estimator.config.gate_reset_count
    moved = xs[50:50 + count, 0::2] + 3.0                # the robot really is somewhere else
    for k in range(count - 1):
        assert estimator.advance((50 + k) * DT, moved[k], U_HOLD).rejected is \
            RejectReason.INNOVATION_GATE
    step = estimator.advance((49 + count) * DT, moved[-1], U_HOLD)
    assert step.event is StepEvent.RECOVERED and step.health == FilterHealth.DIVERGED
    np.testing.assert_allclose(step.x[0::2], moved[-1], atol=1e-12)
    np.testing.assert_array_equal(step.x[1::2], 0.0)
    np.testing.assert_array_equal(step.P, estimator.filter.P)
    assert estimator.last_stamp == (49 + count) * DT


def test_a_gate_rejection_streak_is_broken_by_a_good_measurement():
    estimator, xs = _running()
    count = estimator.config.gate_reset_count
    k = 50
    for _ in range(3):
        for _ in range(count - 1):
            assert estimator.advance(k * DT, xs[k, 0::2] + 3.0, U_HOLD).accepted is False
            k += 1
        assert estimator.advance(k * DT, xs[k, 0::2], U_HOLD).event is StepEvent.UPDATED
        k += 1
    assert estimator.events[StepEvent.RECOVERED] == 0


def test_a_single_future_stamp_is_rejected_not_adopted():
    """One message stamped years ahead used to restart the filter and lock out the real stream."""
    estimator, xs = _running()
    before = _state(estimator)
    step = estimator.advance(50 * DT + 3.0e8, xs[50, 0::2], U_HOLD)
    assert step.rejected is RejectReason.STAMP_JUMP
    _unchanged(estimator, before)
    for k in range(50, 60):
        step = estimator.advance(k * DT, xs[k, 0::2], U_HOLD)
        assert step.event is StepEvent.UPDATED and step.health == FilterHealth.OK


def test_a_stream_that_really_jumped_is_reanchored():
    estimator, xs = _running()
    n = estimator.config.reanchor_count
    for jump in (+1.0e8, -40.0 * DT):                   # far ahead, then back (a sim reset)
        t0 = estimator.last_stamp + jump
        for k in range(n - 1):
            step = estimator.advance(t0 + k * DT, xs[k, 0::2], U_HOLD)
            assert not step.accepted and step.rejected in (RejectReason.STAMP_JUMP,
                                                           RejectReason.STAMP_BEFORE_LAST)
        step = estimator.advance(t0 + (n - 1) * DT, xs[n - 1, 0::2], U_HOLD)
        assert step.event is StepEvent.REANCHORED and step.accepted
        assert estimator.last_stamp == t0 + (n - 1) * DT
        np.testing.assert_allclose(step.x[0::2], xs[n - 1, 0::2], atol=1e-12)
        step = estimator.advance(t0 + n * DT, xs[n, 0::2], U_HOLD)
        assert step.event is StepEvent.UPDATED


def test_inconsistent_wild_stamps_never_reanchor():
    estimator, xs = _running()
    for k in range(20):                                 # each one far from the previous
        step = estimator.advance(1.0e6 * (k + 1), xs[50, 0::2], U_HOLD)
        assert step.rejected is RejectReason.STAMP_JUMP
    assert estimator.events[StepEvent.REANCHORED] == 0
    assert estimator.advance(50 * DT, xs[50, 0::2], U_HOLD).event is StepEvent.UPDATED


def test_reset_always_recovers():
    estimator, xs = _running()
    estimator.advance(1.0e8, xs[50, 0::2], U_HOLD)
    estimator.advance(math.nan, xs[50, 0::2], U_HOLD)
    estimator.reset()
    step = estimator.advance(0.0, xs[0, 0::2], U_HOLD)
    assert step.event is StepEvent.STARTED and step.health == FilterHealth.OK


def test_non_finite_stamp_is_rejected():
    estimator, xs = _running()
    before = _state(estimator)
    assert estimator.advance(math.inf, xs[50, 0::2], U_HOLD).rejected is \
        RejectReason.INVALID_STAMP
    _unchanged(estimator, before)


def test_a_missing_first_measurement_does_not_start():
    estimator = StateEstimator(config_1khz())
    step = estimator.advance(0.0, None, U_HOLD)
    assert step.rejected is RejectReason.NO_START and estimator.last_stamp is None
    assert np.isfinite(step.x).all()


def test_diverged_estimate_restarts_at_the_measurement_and_output_stays_finite():
    estimator, xs = _running()
    estimator.filter.x = estimator.filter.x + [0, 1e300, 0, 0, 0, 0]     # a runaway estimate
    step = estimator.advance(50 * DT, xs[50, 0::2], U_HOLD)
    assert step.event is StepEvent.RECOVERED and step.health == FilterHealth.DIVERGED
    assert np.isfinite(step.x).all() and np.isfinite(step.P).all()
    np.testing.assert_allclose(step.x[0::2], xs[50, 0::2], atol=1e-12)


def test_implausible_rates_count_as_divergence():
    config = config_1khz(max_abs_rate=1.0)
    estimator, xs = _running(config=config)
    estimator.filter.x = estimator.filter.x + [0, 5.0, 0, 0, 0, 0]       # finite but absurd
    step = estimator.advance(50 * DT, xs[50, 0::2], U_HOLD)
    assert step.health == FilterHealth.DIVERGED and np.abs(step.x[1::2]).max() <= 1.0


def test_divergence_without_a_measurement_waits_for_one():
    estimator, xs = _running()
    estimator.filter.x = estimator.filter.x + [0, 1e300, 0, 0, 0, 0]
    step = estimator.advance(50 * DT, None, U_HOLD)
    assert step.event is StepEvent.DIVERGED and step.health == FilterHealth.DIVERGED
    assert np.isfinite(step.x).all() and estimator.last_stamp is None
    assert estimator.advance(51 * DT, xs[51, 0::2], U_HOLD).event is StepEvent.STARTED


def test_hostile_stream_never_yields_non_finite_or_healthy_garbage():
    """Random mix of good, NaN, huge, glitched and badly stamped samples."""
    rng = np.random.default_rng(7)
    xs = _trajectory(2000)
    estimator = StateEstimator(config_1khz())
    for k in range(2000):
        y, t = xs[k, 0::2].copy(), k * DT
        kind = rng.integers(8)
        if kind == 0:
            y[rng.integers(3)] = rng.choice([math.nan, math.inf, 1e306, -1e3, 1e200])
        elif kind == 1:
            y += rng.normal(0.0, 20.0, 3)                # glitches of several rad
        elif kind == 2:
            t = rng.choice([t + 1e9, t - 5.0, t + 20.0, t])
        step = estimator.advance(t, y, U_HOLD)
        assert np.isfinite(step.x).all() and np.isfinite(step.P).all()
        if step.health == FilterHealth.OK and k > 200:
            assert np.abs(step.x[0::2] - xs[k, 0::2]).max() < 0.05, (k, kind, step.event)
            assert np.abs(step.x[1::2]).max() < 50.0


@pytest.mark.parametrize('field, value', [('max_stamp_jump', 0.5), ('gate', -1.0),
                                          ('gate', math.nan), ('gate_reset_count', 0),
                                          ('reanchor_count', 1.5), ('max_abs_angle', -1.0),
                                          ('max_abs_rate', math.inf)])
def test_bad_safety_config_names_the_field(field, value):
    with pytest.raises(FilterConfigError, match=field):
        config_1khz(**{field: value})


def test_no_gate_accepts_glitches():
    estimator, xs = _running(config=config_1khz(gate=0.0))
    step = estimator.advance(50 * DT, xs[50, 0::2] + 3.0, U_HOLD)
    assert step.event is StepEvent.UPDATED


def _run_with_a_dead_actuator(config):
    """PD on the estimate from setpoint 1; for 300 ms the plant gets zero torque (a stale command
    zeroed by the actuator) while the estimator believes the commanded one. Returns the events."""
    estimator = StateEstimator(config)
    x = np.zeros(6)
    x[0::2] = SETPOINT_1
    events = []
    u = U_HOLD
    for k in range(1500):
        step = estimator.advance(k * DT, x[0::2], u)
        events.append(step.event)
        u = np.clip(U_HOLD + 40.0 * (SETPOINT_1[:2] - step.x[[0, 2]]) - 10.0 * step.x[[1, 3]],
                    [-200.0, -300.0], [200.0, 300.0])
        applied = np.zeros(2) if 1000 <= k < 1300 else u
        x = rk4_step(x, applied, DT, RobotParams(), substeps=4)
    return events


def test_an_unknown_torque_is_a_model_error_not_an_outlier():
    """The innovations of a dead actuator reach d of about 28: the default gate uses them all
    (a tight gate would reject the true robot and restart over and over)."""
    events = _run_with_a_dead_actuator(config_1khz())
    assert set(events[1:]) == {StepEvent.UPDATED}
    tight = _run_with_a_dead_actuator(config_1khz(gate=10.0))
    assert StepEvent.REJECTED in tight


def _held_with_a_torque_error(config, seconds=6.0, error=(5.0, 0.0)):
    """Estimates of a robot held at rest at setpoint 1 while the estimator is told a torque
    ``error`` [N m] off the one that holds it (an unmodelled constant torque)."""
    estimator = StateEstimator(config)
    told = U_HOLD + np.array(error)
    steps = [estimator.advance(k * DT, SETPOINT_1, told) for k in range(int(seconds / DT))]
    return estimator, steps[-1]


def test_angle_bias_correction_removes_the_bias_of_an_unmodelled_torque():
    low_q = dict(Q=(1e-8, 1e-2) * 3, R=(1e-3,) * 3, theta=0.0)
    from brachiation_estimator import FilterConfig
    _, biased = _held_with_a_torque_error(config_1khz(filter=FilterConfig.paper(**low_q)))
    estimator, corrected = _held_with_a_torque_error(config_1khz(
        filter=FilterConfig.paper(**low_q), bias_time_constant=0.2))
    bias = np.abs(biased.x[0::2] - SETPOINT_1).max()
    assert bias > 1e-2, f'the low-Q filter should be biased by 5 N m, got {bias:.3g} rad'
    np.testing.assert_allclose(corrected.x[0::2], SETPOINT_1, atol=1e-3 * bias)
    # the filter's own state is the uncorrected one; only the returned estimate moves
    np.testing.assert_array_equal(estimator.filter.x, biased.x)
    np.testing.assert_allclose(estimator.angle_bias, SETPOINT_1 - biased.x[0::2], rtol=1e-3)


def test_angle_bias_correction_off_returns_the_filters_own_estimate():
    estimator, step = _held_with_a_torque_error(config_1khz(), seconds=0.05)
    assert step.x is estimator.filter.x
    np.testing.assert_array_equal(estimator.angle_bias, 0.0)


def test_angle_bias_correction_restarts_with_the_filter():
    estimator, _ = _held_with_a_torque_error(config_1khz(bias_time_constant=0.2),
                                             seconds=0.5)
    assert np.abs(estimator.angle_bias).max() > 0.0
    step = estimator.advance(10.0, SETPOINT_1, U_HOLD)        # a gap > max_gap: restart
    assert step.event is StepEvent.RESTARTED
    np.testing.assert_array_equal(estimator.angle_bias, 0.0)
    np.testing.assert_array_equal(step.x[0::2], estimator.filter.x[0::2])
