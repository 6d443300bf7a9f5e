"""One range per quantity that moves the robot (issue 22: inputs range-checked unlike their
siblings; no legal state rejected forever). The table is in docs/reliability.md."""
import math

import numpy as np
import pytest

from brachiation_control.controller_loop import ControlMode
from brachiation_control.controller_settings import ControllerNodeSettings
from brachiation_control.input_guard import EstimateGuard, EstimateLimits
from brachiation_control.setpoint_queue import MAX_SETPOINT_ANGLE
from brachiation_estimator.estimator import EstimatorConfig
from brachiation_experiments import scenario
from brachiation_model.state_ranges import (MAX_ABS_SETPOINT_ANGLE, MAX_ABS_STATE_ANGLE,
                                            MAX_ABS_STATE_RATE)
from test_loop_policy import X, controller_loop

TURNS = -2 * math.pi * 93     # -584 rad: the passive link of a robot that spun out of control


def test_the_same_quantity_has_the_same_range_wherever_it_enters():
    estimator, controller = EstimatorConfig(), EstimateLimits()
    # a state angle / rate: measured (estimator), estimated (controller), reference points
    assert estimator.max_abs_angle == controller.max_abs_angle == MAX_ABS_STATE_ANGLE
    assert estimator.max_abs_rate == controller.max_abs_rate == MAX_ABS_STATE_RATE
    # a setpoint angle: the controller's topic and parameter, the scenario files
    assert MAX_SETPOINT_ANGLE == scenario.MAX_ABS_ANGLE == MAX_ABS_SETPOINT_ANGLE
    inside, outside = MAX_ABS_SETPOINT_ANGLE - 1e-9, MAX_ABS_SETPOINT_ANGLE + 1e-9
    ControllerNodeSettings(default_setpoint=(inside, 0.0, 0.0))
    with pytest.raises(ValueError):
        ControllerNodeSettings(default_setpoint=(outside, 0.0, 0.0))


def test_a_wound_up_state_the_estimator_passes_is_used_by_the_controller():
    """An estimate the estimator publishes (its range) is one the controller uses: the
    controller wraps its angle errors, so it commands as for the unwound state (recapture),
    instead of rejecting every estimate for good (100 rad, before)."""
    wound = X.copy()
    wound[4] += TURNS
    assert abs(wound[4]) <= EstimatorConfig().max_abs_angle
    guard = EstimateGuard()
    assert guard.check(1.0, wound) == (True, None)
    loop, _, _ = controller_loop()
    plain, _, _ = controller_loop()
    for k in range(5):
        wound_result = loop.on_estimate(0.001 * k, wound)
        plain_result = plain.on_estimate(0.001 * k, X)
        assert wound_result.mode is ControlMode.ACTIVE, wound_result.message
        np.testing.assert_allclose(wound_result.command, plain_result.command, rtol=1e-6,
                                   atol=1e-6)
    assert loop.rejected_messages == 0


@pytest.mark.parametrize('value', [MAX_ABS_STATE_ANGLE * 1.0001, 1e306, -math.inf])
def test_beyond_the_state_range_is_rejected_and_a_valid_estimate_recaptures(value):
    loop, _, _ = controller_loop()
    loop.on_estimate(0.0, X)
    bad = X.copy()
    bad[0] = value
    loop.on_estimate(0.001, bad)
    assert loop.rejected_messages == 1
    assert loop.on_estimate(0.002, X).mode is ControlMode.ACTIVE
