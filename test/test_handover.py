"""One hand-over, in the cores: the map of x, its Jacobian for P and the target map
(:mod:`brachiation_model.hybrid`), called by the estimator, the controller and the simulator; the
model switched to the holding gripper's (:func:`~brachiation_model.hybrid.params_holding`)."""
import math

import numpy as np
import pytest

from brachiation_control.controller_config import ControllerConfig
from brachiation_control.controller_factory import make_controller
from brachiation_estimator.estimator import EstimatorConfig, StateEstimator
from brachiation_estimator.filter_config import FilterConfig
from brachiation_model import RobotParams, equilibrium_torque
from brachiation_model.angles import wrap_angle
from brachiation_model.hybrid import (HANDOVER_JACOBIAN, handover_covariance, handover_setpoint,
                                      handover_state, params_holding, swapped_params)

POSE = (math.pi / 4, -math.pi / 2, math.pi / 4)
ASYMMETRIC = RobotParams(m1=1.0, m2=1.3, l1=1.0, l2=1.3)   # links 1, 2 differ by 30 %


def test_handover_jacobian_is_the_derivative_of_the_map():
    rng = np.random.default_rng(1)
    for _ in range(20):
        x = rng.uniform(-1.0, 1.0, 6)
        for j in range(6):
            step = np.zeros(6)
            step[j] = 1e-6
            column = handover_state(x + step) - handover_state(x - step)
            column[0::2] = [wrap_angle(v) for v in column[0::2]]
            np.testing.assert_allclose(column / 2e-6, HANDOVER_JACOBIAN[:, j], atol=1e-8)
    np.testing.assert_array_equal(HANDOVER_JACOBIAN @ HANDOVER_JACOBIAN, np.eye(6))


def test_the_target_map_is_the_angle_part_of_the_state_map():
    x = np.array((POSE[0], 0.0, POSE[1], 0.0, POSE[2], 0.0))
    np.testing.assert_array_equal(handover_setpoint(POSE), handover_state(x)[0::2])
    np.testing.assert_allclose(handover_setpoint(handover_setpoint(POSE)), POSE, atol=1e-15)


def test_estimator_hand_over_maps_the_estimate_its_covariance_and_switches_the_model():
    config = EstimatorConfig(filter=FilterConfig.paper(params=ASYMMETRIC))
    estimator = StateEstimator(config)
    estimator.hand_over('A')                                 # already A: nothing
    assert estimator.filter.params == ASYMMETRIC
    estimator.advance(0.0, np.array(POSE), np.zeros(2))
    estimator.advance(0.001, np.array(POSE) + 1e-4, np.zeros(2))
    x, P = estimator.filter.x.copy(), estimator.filter.P.copy()
    estimator.hand_over('B')
    assert estimator.gripper == 'B'
    assert estimator.filter.params == swapped_params(ASYMMETRIC) != ASYMMETRIC
    np.testing.assert_allclose(estimator.filter.x, handover_state(x), atol=1e-15)
    np.testing.assert_allclose(estimator.filter.P, HANDOVER_JACOBIAN @ P @ HANDOVER_JACOBIAN.T,
                               atol=1e-15)
    np.testing.assert_array_equal(handover_covariance(P), estimator.filter.P)
    estimator.hand_over('B')                                 # the same gripper again: nothing
    np.testing.assert_allclose(estimator.filter.x, handover_state(x), atol=1e-15)
    estimator.hand_over('A')                                 # an involution
    np.testing.assert_allclose(estimator.filter.x, x, atol=1e-12)
    assert estimator.filter.params == ASYMMETRIC and estimator.last_stamp == 0.001
    with pytest.raises(ValueError):
        estimator.hand_over('C')


def test_estimator_hand_over_before_the_start_only_switches_the_model():
    estimator = StateEstimator(EstimatorConfig(filter=FilterConfig.paper(params=ASYMMETRIC)))
    estimator.hand_over('B')
    assert estimator.last_stamp is None and estimator.filter.params == swapped_params(ASYMMETRIC)


@pytest.mark.parametrize('controller_type', ['hinf', 'lqr', 'pd', 'mpc'])
def test_controller_hand_over_holds_the_same_pose_on_the_holding_gripper_model(controller_type):
    controller = make_controller(ControllerConfig(model=ASYMMETRIC,
                                                  controller_type=controller_type))
    hanging_b = handover_setpoint(POSE)
    controller.set_setpoint(POSE)
    controller.hand_over('B')
    assert controller.gripper == 'B'
    np.testing.assert_allclose(controller.setpoint[0::2], hanging_b, atol=1e-15)
    # the feedforward is the equilibrium torque of the pose on the swapped model, not the nominal
    swapped = params_holding('B', ASYMMETRIC)
    np.testing.assert_allclose(controller.u_d, equilibrium_torque(hanging_b, swapped),
                               atol=1e-12)
    assert not np.allclose(controller.u_d, equilibrium_torque(hanging_b, ASYMMETRIC))
    controller.hand_over('B', map_target=True)               # the same gripper: nothing
    np.testing.assert_allclose(controller.setpoint[0::2], hanging_b, atol=1e-15)
    controller.hand_over('A', map_target=False)              # model only
    np.testing.assert_allclose(controller.setpoint[0::2], hanging_b, atol=1e-15)
