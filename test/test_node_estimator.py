"""estimator_node over real DDS: fed by sim_node it converges; bad input is rejected or reported."""
import math

import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from brachiation_common import topics
from brachiation_common.conversions import joint_state_msg, seconds_to_stamp
from brachiation_common.parameters import NodeParameterError
from brachiation_common.qos import LOOP_QOS
from brachiation_estimator.estimator_node import EstimatorNode
from brachiation_model import paper, RobotParams, equilibrium_torque
from brachiation_msgs.msg import StateEstimate
from brachiation_sim.sim_node import SimNode
from conftest import Peer, spin_until

SETPOINT_1 = np.array(paper.SETPOINT_1)
JOINTS = ['joint1', 'joint2', 'joint3']


def _peer(executor, context):
    """The test peer: records estimates and ground truth, can publish joint_states and commands."""
    peer = Peer(executor, context, 'estimator_test_peer')
    peer.estimates = peer.record(StateEstimate, topics.STATE_ESTIMATE)
    peer.joint_estimates = peer.record(JointState, topics.ESTIMATED_JOINT_STATES)
    peer.truth = peer.record(JointState, topics.GROUND_TRUTH)
    peer.commands = peer.publisher(Float64MultiArray, topics.EFFORT_COMMANDS)
    peer.measurements = peer.publisher(JointState, topics.JOINT_STATES)
    return peer


@pytest.mark.slow
def test_estimate_fed_by_the_simulator_converges(executor, ros_context):
    """Lockstep loop sim -> estimator -> peer (constant holding torque) -> sim, 1.5 s."""
    initial = [SETPOINT_1[0] + 0.1, 0.0, SETPOINT_1[1] + 0.1, 0.0, SETPOINT_1[2] + 0.1, 0.0]
    estimator = EstimatorNode(context=ros_context, parameter_overrides=[   # every step
        Parameter('estimated_joint_states.rate', value=0.0)])
    executor.add_node(estimator)
    peer = _peer(executor, ros_context)
    torque = equilibrium_torque(SETPOINT_1, RobotParams()).tolist()
    peer.node.create_subscription(
        StateEstimate, topics.STATE_ESTIMATE,
        lambda msg: peer.commands.publish(Float64MultiArray(data=torque)), LOOP_QOS)
    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter('time_mode', value='lockstep'), Parameter('initial_state', value=initial)])
    executor.add_node(sim)
    steps = 1500
    assert spin_until(executor, lambda: len(peer.truth) > steps and len(peer.estimates) > steps,
                      timeout=60.0), f'loop stalled at {len(peer.truth)} steps'
    truth = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in peer.truth}
    errors = []
    for estimate in peer.estimates:
        t = estimate.header.stamp.sec + estimate.header.stamp.nanosec * 1e-9
        m = truth.get((estimate.header.stamp.sec, estimate.header.stamp.nanosec))
        if m is None or t < 1.0:
            continue
        errors.append(np.r_[np.subtract(estimate.position, m.position),
                            np.subtract(estimate.velocity, m.velocity)])
        assert estimate.health == StateEstimate.HEALTH_OK and estimate.healthy
    errors = np.array(errors)
    assert len(errors) > 300
    rmse = np.sqrt(np.mean(errors ** 2, axis=0))
    assert np.all(rmse[:3] < 1e-4), f'angle RMSE after 1 s {rmse[:3]}'
    assert np.all(rmse[3:] < 1e-3), f'rate RMSE after 1 s {rmse[3:]}'
    # the robot really moved: the rates are not trivially zero
    assert max(abs(v) for m in peer.truth for v in m.velocity) > 0.05
    assert len(peer.joint_estimates) >= len(peer.estimates) - 5
    assert len(peer.joint_estimates[-1].velocity) == 3


def _measure(peer, t, positions, names=JOINTS):
    peer.measurements.publish(joint_state_msg(names, seconds_to_stamp(t), positions))


def _started(executor, ros_context):
    estimator = EstimatorNode(context=ros_context)
    executor.add_node(estimator)
    peer = _peer(executor, ros_context)
    assert spin_until(executor, lambda: peer.measurements.get_subscription_count() > 0
                      and estimator.count_subscribers(topics.STATE_ESTIMATE) > 0)
    _measure(peer, 0.001, SETPOINT_1)
    assert spin_until(executor, lambda: len(peer.estimates) == 1)
    return estimator, peer


@pytest.mark.parametrize('names, positions', [
    (['joint1', 'joint2', 'elbow'], [0.1, 0.2, 0.3]),      # unknown name
    (['joint1', 'joint2'], [0.1, 0.2]),                    # missing joint
    (['joint1', 'joint2', 'joint3'], [0.1, 0.2]),          # length mismatch
    (['joint1', 'joint1', 'joint3'], [0.1, 0.2, 0.3]),     # duplicate
])
def test_bad_joint_states_are_rejected(executor, ros_context, names, positions):
    estimator, peer = _started(executor, ros_context)
    _measure(peer, 0.002, positions, names)
    assert spin_until(executor, lambda: estimator.rejected_messages == 1), 'not rejected'
    executor.spin_once(timeout_sec=0.05)
    assert len(peer.estimates) == 1, 'a rejected message must not produce an estimate'


def test_joint_order_does_not_matter(executor, ros_context):
    estimator, peer = _started(executor, ros_context)
    _measure(peer, 0.002, [SETPOINT_1[2], SETPOINT_1[0], SETPOINT_1[1]],
             ['joint3', 'joint1', 'joint2'])
    assert spin_until(executor, lambda: len(peer.estimates) == 2)
    np.testing.assert_allclose(peer.estimates[-1].position, SETPOINT_1, atol=1e-3)


@pytest.mark.parametrize('bad', [math.nan, math.inf])
def test_nan_measurement_predicts_and_reports(executor, ros_context, bad):
    estimator, peer = _started(executor, ros_context)
    _measure(peer, 0.002, [bad, SETPOINT_1[1], SETPOINT_1[2]])
    assert spin_until(executor, lambda: len(peer.estimates) == 2)
    estimate = peer.estimates[-1]
    assert estimate.health == StateEstimate.HEALTH_NO_MEASUREMENT and not estimate.healthy
    assert all(math.isfinite(v) for v in estimate.position)
    assert estimate.message
    _measure(peer, 0.003, SETPOINT_1)
    assert spin_until(executor, lambda: len(peer.estimates) == 3)
    assert peer.estimates[-1].health == StateEstimate.HEALTH_OK


def test_resent_and_old_measurements_are_not_used(executor, ros_context):
    """A re-sent stamp gets the same estimate again (it may have been lost on its way to the
    controller, which ignores one it has); an older one is answered with the held estimate at
    its stamp (so a lockstep loop does not stall on it); neither changes the filter."""
    estimator, peer = _started(executor, ros_context)
    _measure(peer, 0.001, np.add(SETPOINT_1, 0.02))   # re-sent stamp (other values: ignored)
    _measure(peer, 0.0005, np.add(SETPOINT_1, 0.01))  # older
    _measure(peer, 0.002, SETPOINT_1)
    assert spin_until(executor, lambda: len(peer.estimates) == 4)
    executor.spin_once(timeout_sec=0.05)
    assert len(peer.estimates) == 4
    first, again, old, last = peer.estimates
    assert again.header.stamp == first.header.stamp and again.position == first.position
    assert again.health == first.health and again.step == first.step
    assert old.header.stamp.nanosec == 500_000 and 'stamp before the last' in old.message
    assert old.health == StateEstimate.HEALTH_NO_MEASUREMENT
    assert list(old.position) == list(first.position), 'the held estimate'
    assert last.header.stamp.nanosec == 2_000_000 and last.health == StateEstimate.HEALTH_OK
    assert last.step == first.step + 1


def test_the_efforts_of_joint_states_are_the_torque_of_the_prediction(executor, ros_context):
    """A measurement carrying efforts (the simulator's commanded torque over the step that ended
    there) is predicted to with them, clipped, not with the last command received: the estimate
    does not depend on which of the two reached the estimator first."""
    from brachiation_estimator.estimator import StateEstimator

    estimator, peer = _started(executor, ros_context)
    peer.commands.publish(Float64MultiArray(data=[50.0, 50.0]))
    assert spin_until(executor, lambda: estimator._u.tolist() == [50.0, 50.0])
    moved = np.add(SETPOINT_1, [0.01, -0.02, 0.005])
    msg = joint_state_msg(JOINTS, seconds_to_stamp(0.002), moved, efforts=[250.0, -5.0, 0.0])
    peer.measurements.publish(msg)
    assert spin_until(executor, lambda: len(peer.estimates) == 2)
    core = StateEstimator(estimator.estimator.config)
    core.advance(0.001, SETPOINT_1, np.zeros(2))
    expected = core.advance(0.002, moved, np.array([200.0, -5.0])).x   # |T1| <= 200
    np.testing.assert_array_equal(peer.estimates[-1].position, expected[0::2])
    np.testing.assert_array_equal(peer.estimates[-1].velocity, expected[1::2])
    _measure(peer, 0.003, moved)                                          # no efforts
    assert spin_until(executor, lambda: len(peer.estimates) == 3)
    without = core.advance(0.003, moved, np.array([50.0, 50.0])).x        # the last command
    np.testing.assert_array_equal(peer.estimates[-1].velocity, without[1::2])


def test_bad_command_is_rejected(executor, ros_context):
    estimator, peer = _started(executor, ros_context)
    peer.commands.publish(Float64MultiArray(data=[1.0, math.nan]))
    assert spin_until(executor, lambda: estimator.rejected_messages == 1)


@pytest.mark.parametrize('name, value', [('theta', -1.0), ('R', [1e-6, 1e-6]),
                                         ('R', [1e-6, 0.0, 1e-6]), ('Q', [1.0] * 5),
                                         ('phi_method', 'euler'), ('model.l3', 5.0)])
def test_bad_parameters_stop_start_up(ros_context, name, value):
    with pytest.raises(NodeParameterError, match=name.split('.')[-1]):
        EstimatorNode(context=ros_context, parameter_overrides=[Parameter(name, value=value)])


def test_long_measurement_gap_restarts_the_filter(executor, ros_context):
    estimator, peer = _started(executor, ros_context)
    moved = np.add(SETPOINT_1, 0.3)
    _measure(peer, 5.0, moved)             # 5 s later (> max_gap = 1 s): restart, not predict
    assert spin_until(executor, lambda: len(peer.estimates) == 2)
    estimate = peer.estimates[-1]
    np.testing.assert_allclose(estimate.position, moved, atol=1e-9)
    np.testing.assert_allclose(estimate.velocity, 0.0, atol=1e-9)


def test_hostile_measurements_are_refused_and_the_real_stream_goes_on(executor, ros_context):
    """1e306 rad, a 1000 rad glitch and a stamp years ahead: none is adopted, control goes on."""
    estimator, peer = _started(executor, ros_context)
    _measure(peer, 0.002, [1e306, SETPOINT_1[1], SETPOINT_1[2]])
    _measure(peer, 0.003, [SETPOINT_1[0], 1000.0, SETPOINT_1[2]])
    assert spin_until(executor, lambda: len(peer.estimates) == 3), 'rejections not reported'
    for estimate, reason, health in zip(
            peer.estimates[1:], ('out of range', 'innovation gate'),
            (StateEstimate.HEALTH_NO_MEASUREMENT, StateEstimate.HEALTH_GATED)):
        assert estimate.health == health and not estimate.healthy
        assert reason in estimate.message, estimate.message
        np.testing.assert_allclose(estimate.position, SETPOINT_1, atol=1e-3)
    _measure(peer, 0.004 + 3.0e8, SETPOINT_1)           # ~10 years ahead: not used
    _measure(peer, 0.004, SETPOINT_1)
    assert spin_until(executor, lambda: len(peer.estimates) == 5)
    executor.spin_once(timeout_sec=0.05)
    wild, last = peer.estimates[-2:]
    assert 'stamp too far ahead' in wild.message and wild.position == peer.estimates[2].position
    assert len(peer.estimates) == 5 and last.header.stamp.sec == 0
    assert last.health == StateEstimate.HEALTH_OK and last.healthy
    assert all(math.isfinite(v) for v in [*last.position, *last.velocity, *last.covariance])
    rejections = estimator.estimator.rejections
    assert sum(rejections.values()) == 3, rejections
