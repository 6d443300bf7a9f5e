"""The finite-difference estimator: angles as measured, backward-difference rates, the
StateEstimator interface (so run_offline takes it)."""
import numpy as np
import pytest

from brachiation_estimator.estimator import RejectReason, StepEvent
from brachiation_estimator.finite_difference import FiniteDifferenceEstimator
from brachiation_estimator.hinf_recursion import FilterHealth


def test_rates_are_backward_differences_and_the_first_is_zero():
    fd = FiniteDifferenceEstimator()
    first = fd.advance(0.0, np.array([0.1, 0.2, 0.3]), np.zeros(2))
    assert first.event is StepEvent.STARTED
    np.testing.assert_array_equal(first.x, [0.1, 0.0, 0.2, 0.0, 0.3, 0.0])
    step = fd.advance(0.002, np.array([0.1002, 0.1996, 0.3]), np.array([5.0, 1.0]))
    assert step.event is StepEvent.UPDATED and step.health is FilterHealth.OK
    np.testing.assert_allclose(step.x, [0.1002, 0.1, 0.1996, -0.2, 0.3, 0.0], atol=1e-12)
    assert np.isnan(step.P).all() and step.innovation is None


def test_stamps_and_missing_measurements_follow_the_state_estimator_rules():
    fd = FiniteDifferenceEstimator(max_gap=0.5)
    fd.advance(1.0, np.array([0.0, 0.0, 0.0]), np.zeros(2))
    assert fd.advance(1.0, np.ones(3), np.zeros(2)).rejected is RejectReason.DUPLICATE_STAMP
    assert fd.advance(0.5, np.ones(3), np.zeros(2)).rejected is RejectReason.STAMP_BEFORE_LAST
    held = fd.advance(1.1, np.array([np.nan, 0.0, 0.0]), np.zeros(2))
    assert held.health is FilterHealth.NO_MEASUREMENT and not held.x.any()
    restarted = fd.advance(2.0, np.ones(3), np.zeros(2))
    assert restarted.event is StepEvent.RESTARTED and restarted.x[1] == 0.0
    with pytest.raises(ValueError, match='max_gap'):
        FiniteDifferenceEstimator(max_gap=0.0)


def test_offline_loop_runs_with_the_finite_differences():
    from brachiation_experiments.offline_loop import run_offline
    from brachiation_experiments.scenario import validate_scenario

    scenario = validate_scenario({'name': 'fd', 'duration': 0.1, 'control_period': 0.002,
                                  'setpoints': [{'t': 0.0, 'theta': ['pi/4', 'pi/2', 'pi/4']}]})
    run = run_offline(scenario, estimator=lambda config: FiniteDifferenceEstimator(
        config.max_gap)).run
    # the estimate is the measurement (noise-free: the true angles) and its differences
    np.testing.assert_array_equal(run.x_est[:, 0::2], run.x[:, 0::2])
    np.testing.assert_allclose(run.x_est[1:, 1], np.diff(run.x[:, 0]) / 0.002, rtol=1e-9)
