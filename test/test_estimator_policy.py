"""StateEstimator's stepping policy, without ROS: start, restart, gap prediction, stale stamps."""
import math

import numpy as np
import pytest

from brachiation_estimator import (EstimatorConfig, FilterConfigError, FilterHealth,
                                   HInfinityKalmanFilter, RejectReason, StateEstimator,
                                   StepEvent)
from brachiation_model import RobotParams, equilibrium_torque, rk4_step

SETPOINT_1 = np.array([math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5])
U_HOLD = equilibrium_torque(SETPOINT_1, RobotParams())
DT = 1e-3  # s: the default nominal period (rate 1 kHz)


def _trajectory(n, dt=DT, kick=0.2):
    """Plant states every ``dt`` from near setpoint 1, holding torque (the robot swings)."""
    x = np.zeros(6)
    x[0::2] = SETPOINT_1 + kick
    xs = [x]
    for _ in range(n - 1):
        x = rk4_step(x, U_HOLD, dt, RobotParams(), substeps=4)
        xs.append(x)
    return np.array(xs)


def test_first_measurement_starts_at_the_measured_angles_and_updates():
    estimator = StateEstimator()
    y = SETPOINT_1 + 0.01
    step = estimator.advance(0.5, y, U_HOLD)
    assert step.event is StepEvent.STARTED and step.accepted and step.predictions == 0
    assert step.health == FilterHealth.OK
    np.testing.assert_allclose(step.innovation, 0.0, atol=0.0)     # started at y itself
    np.testing.assert_allclose(step.x[0::2], y, atol=1e-12)
    np.testing.assert_array_equal(step.x[1::2], 0.0)
    assert estimator.last_stamp == 0.5
    # the same as a filter started by hand at y and updated with y
    flt = HInfinityKalmanFilter()
    x0 = np.zeros(6)
    x0[0::2] = y
    flt.reset(x0)
    flt.update(y)
    np.testing.assert_array_equal(step.x, flt.x)
    np.testing.assert_array_equal(step.P, flt.P)


def test_first_measurement_can_start_at_x0():
    estimator = StateEstimator(EstimatorConfig(init_from_first_measurement=False))
    step = estimator.advance(0.0, SETPOINT_1, U_HOLD)
    flt = HInfinityKalmanFilter()
    flt.update(SETPOINT_1)
    np.testing.assert_array_equal(step.x, flt.x)


def test_gap_longer_than_max_gap_restarts():
    estimator = StateEstimator(EstimatorConfig(max_gap=0.5))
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
    estimator = StateEstimator()
    for i in range(3):
        estimator.advance(i * DT, xs[i, 0::2], u)
    reference = HInfinityKalmanFilter(estimator.config.filter)
    reference.reset(estimator.filter.x, estimator.filter.P)
    t_next = (2 + k) * DT
    step = estimator.advance(t_next, xs[2 + k, 0::2], u)
    assert step.event is StepEvent.UPDATED and step.predictions == k
    for _ in range(k):
        reference.predict(u, (t_next - 2 * DT) / k)
    reference.update(xs[2 + k, 0::2])
    np.testing.assert_array_equal(step.x, reference.x)
    np.testing.assert_array_equal(step.P, reference.P)
    assert step.health == FilterHealth.OK


def test_split_gap_equals_k_single_period_steps():
    """Predicting 3 periods at once equals three 1-period predictions with no update between."""
    xs = _trajectory(6)
    a, b = StateEstimator(), HInfinityKalmanFilter()
    a.advance(0.0, xs[0, 0::2], U_HOLD)
    b.reset(a.filter.x, a.filter.P)
    step = a.advance(3 * DT, xs[3, 0::2], U_HOLD)
    for _ in range(3):
        b.predict(U_HOLD, DT)
    b.update(xs[3, 0::2])
    np.testing.assert_allclose(step.x, b.x, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(step.P, b.P, rtol=1e-10, atol=1e-18)


def test_duplicate_and_older_stamps_are_ignored_and_counted():
    xs = _trajectory(4)
    estimator = StateEstimator()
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
    estimator = StateEstimator()
    estimator.advance(0.0, SETPOINT_1, U_HOLD)
    step = estimator.advance(DT, np.array([math.nan, 0.0, 0.0]), U_HOLD)
    assert step.health == FilterHealth.NO_MEASUREMENT and step.innovation is None
    assert estimator.advance(2 * DT, SETPOINT_1, U_HOLD).health == FilterHealth.OK


def test_reset_starts_again_at_the_next_measurement():
    estimator = StateEstimator()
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
        EstimatorConfig(**{field: value})
