"""controller_node over real DDS: setpoints, status with a verified Riccati gain, safe torque."""
import math

import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from brachiation_common import topics
from brachiation_common.conversions import joint_state_msg, seconds_to_stamp
from brachiation_common.parameters import NodeParameterError
from brachiation_common.qos import SETPOINT_QOS
from brachiation_control.controller_node import ControllerNode
from brachiation_msgs.msg import ControllerStatus, StateEstimate
from conftest import Peer, spin_until

JOINTS = ['joint1', 'joint2', 'joint3']


def _theta(a):
    return [math.pi / a, 2 * math.pi / a, math.pi / 2 - math.pi / a]


def _peer(executor, context):
    """The test peer: publishes estimates and setpoints; records commands and statuses."""
    peer = Peer(executor, context, 'controller_test_peer')
    peer.commands = peer.record(Float64MultiArray, topics.EFFORT_COMMANDS)
    peer.statuses = peer.record(ControllerStatus, topics.CONTROLLER_STATUS)
    peer.estimates = peer.publisher(StateEstimate, topics.STATE_ESTIMATE)
    peer.setpoints = peer.publisher(JointState, topics.SETPOINT, SETPOINT_QOS)
    return peer


def publish_estimate(peer, t, theta, rates=(0.0, 0.0, 0.0), names=JOINTS):
    msg = StateEstimate(name=list(names), position=[float(v) for v in theta],
                        velocity=[float(v) for v in rates], healthy=True)
    msg.header.stamp = seconds_to_stamp(t)
    peer.estimates.publish(msg)


def publish_setpoint(peer, theta, t=0.0, names=JOINTS):
    peer.setpoints.publish(joint_state_msg(names, seconds_to_stamp(t), theta))


def _lockstep(executor, ros_context, **params):
    # approach_shaping off: these tests read a setpoint's timing from the step's own error
    # (x - setpoint); the shaping, which starts from the state, is test_control_approach.py's
    params = {'approach_shaping': False, **params}
    overrides = [Parameter('tick_mode', value='on_estimate'),
                 Parameter('use_default_setpoint', value=False)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    node = ControllerNode(context=ros_context, parameter_overrides=overrides)
    executor.add_node(node)
    peer = _peer(executor, ros_context)
    assert spin_until(executor, lambda: peer.estimates.get_subscription_count() > 0
                      and node.count_subscribers(topics.CONTROLLER_STATUS) > 0
                      and peer.setpoints.get_subscription_count() > 0)
    return node, peer


def test_setpoint_gives_status_with_verified_riccati_gain(executor, ros_context):
    node, peer = _lockstep(executor, ros_context)
    setpoint = _theta(5)
    publish_setpoint(peer, setpoint)
    executor.spin_once(timeout_sec=0.1)
    publish_estimate(peer, 0.001, np.add(setpoint, 0.05))
    assert spin_until(executor, lambda: peer.statuses and peer.commands), 'no tick'
    status = peer.statuses[-1]
    assert status.mode == ControllerStatus.MODE_ACTIVE, status.message
    assert status.riccati_ok and not status.gain_reused
    assert (status.gain_rows, status.gain_cols) == (2, 6)
    gain = np.array(status.gain)
    assert gain.shape == (12,) and np.all(np.isfinite(gain)) and np.any(gain != 0)
    assert status.p_min_eigenvalue > 0 and status.riccati_residual <= 1e-8
    assert status.solve_time_us > 0 and status.rho > 0 and status.lyapunov_value > 0
    u = np.array(peer.commands[-1].data)
    assert u.shape == (2,) and np.all(np.isfinite(u))
    assert np.all(np.abs(u) <= [200.0, 300.0])
    np.testing.assert_allclose(status.effort, u)
    np.testing.assert_allclose(status.tracking_error[0::2], 0.05, atol=1e-12)


def test_no_estimate_no_command_then_stale_estimate_holds_then_feedforward(executor, ros_context):
    node = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter('rate', value=200.0), Parameter('estimate_timeout', value=0.05),
        Parameter('hold_timeout', value=0.2),
        Parameter('late_bound', value=0.0)])   # the stale rules alone (lateness: test_loop_timing)
    executor.add_node(node)
    peer = _peer(executor, ros_context)
    assert spin_until(executor, lambda: len(peer.statuses) >= 3)
    # idle zero torque would release a simulator waiting for its first command
    assert peer.commands == [], 'a command before any estimate'
    assert peer.statuses[-1].mode == ControllerStatus.MODE_IDLE
    assert 'no state estimate' in peer.statuses[-1].message
    # one estimate, then silence: active, then the last command held, then u_d only
    publish_estimate(peer, 1.0, np.add(_theta(5), 0.02))
    assert spin_until(executor, lambda: peer.statuses[-1].mode == ControllerStatus.MODE_ACTIVE)
    assert peer.commands[-1].data[0] != 0.0
    assert spin_until(executor, lambda: peer.statuses[-1].mode == ControllerStatus.MODE_HOLD,
                      timeout=2.0)
    assert 'stale' in peer.statuses[-1].message
    modes = [s.mode for s in peer.statuses]
    first_hold = modes.index(ControllerStatus.MODE_HOLD)
    assert modes[first_hold - 1] == ControllerStatus.MODE_ACTIVE
    assert list(peer.statuses[first_hold].effort) == list(peer.statuses[first_hold - 1].effort), \
        'HOLD must repeat the last command'
    assert list(peer.commands[-1].data) == list(peer.statuses[first_hold].effort)
    assert spin_until(executor, lambda: peer.statuses[-1].mode == ControllerStatus.MODE_FALLBACK,
                      timeout=2.0)
    np.testing.assert_allclose(peer.commands[-1].data, node.controller.u_d, rtol=0, atol=0)
    assert np.any(node.controller.u_d != 0.0)
    modes = [s.mode for s in peer.statuses]
    first_fallback = modes.index(ControllerStatus.MODE_FALLBACK)
    assert ControllerStatus.MODE_ACTIVE not in modes[first_fallback:]


def test_future_setpoint_switches_at_its_stamp(executor, ros_context):
    node, peer = _lockstep(executor, ros_context)
    publish_setpoint(peer, _theta(5), t=0.0)
    publish_setpoint(peer, _theta(4), t=0.010)
    executor.spin_once(timeout_sec=0.1)
    for k in range(1, 15):
        publish_estimate(peer, 0.001 * k, _theta(5))
        assert spin_until(executor, lambda: len(peer.statuses) == k)
    errors = [s.tracking_error[0] for s in peer.statuses]
    assert all(abs(e) < 1e-12 for e in errors[:9]), 'switched too early'
    assert all(abs(e - (math.pi / 5 - math.pi / 4)) < 1e-12 for e in errors[9:]), \
        'did not switch at t = 10 ms'


def test_bad_setpoints_are_rejected(executor, ros_context):
    node, peer = _lockstep(executor, ros_context, setpoint_policy='reject')
    publish_setpoint(peer, [0.1, 0.2, 0.3], names=['joint1', 'joint2', 'wrist'])
    publish_setpoint(peer, [math.nan, 0.2, 0.3])
    publish_setpoint(peer, [0.5, 0.5, 0.5])   # theta1 + theta3 != pi/2: not an equilibrium
    assert spin_until(executor, lambda: node.rejected_messages == 3)
    publish_estimate(peer, 0.001, _theta(5))
    assert spin_until(executor, lambda: peer.statuses)
    assert peer.statuses[-1].mode == ControllerStatus.MODE_IDLE
    assert 'no setpoint' in peer.statuses[-1].message
    assert list(peer.commands[-1].data) == [0.0, 0.0], 'no valid setpoint: no feedback torque'


def test_off_equilibrium_setpoint_is_accepted_with_policy_warn(executor, ros_context):
    node, peer = _lockstep(executor, ros_context, setpoint_policy='warn')
    publish_setpoint(peer, [0.5, 0.5, 0.5])
    executor.spin_once(timeout_sec=0.1)
    publish_estimate(peer, 0.001, [0.5, 0.5, 0.5])
    assert spin_until(executor, lambda: peer.statuses)
    assert node.rejected_messages == 0
    assert 'equilibrium' in peer.statuses[-1].message


def test_bad_estimates_are_rejected(executor, ros_context):
    node, peer = _lockstep(executor, ros_context)
    publish_setpoint(peer, _theta(5))
    executor.spin_once(timeout_sec=0.1)
    publish_estimate(peer, 0.001, [math.nan, 0.0, 0.0])
    publish_estimate(peer, 0.002, [0.1, 0.2], names=['joint1', 'joint2'])
    assert spin_until(executor, lambda: node.rejected_messages == 2)
    assert not peer.statuses, 'a rejected estimate must not tick the controller'


@pytest.mark.parametrize('name, value', [('r', -1.0), ('q_diag', [1.0] * 5),
                                         ('controller_type', 'ilqr'), ('tick_mode', 'sometimes'),
                                         ('model.torque_limits', [1.0, -1.0]),
                                         ('linearize_at', 'nowhere'), ('model.m2', 0.0)])
def test_bad_parameters_stop_start_up(ros_context, name, value):
    with pytest.raises(NodeParameterError, match=name.split('.')[-1]):
        ControllerNode(context=ros_context, parameter_overrides=[Parameter(name, value=value)])


def test_riccati_failure_is_reported_and_safe(executor, ros_context):
    """rho far below rho_min, no rho raise: every solve fails; the node keeps ticking safely."""
    node, peer = _lockstep(executor, ros_context, rho=1e-3, rho_max_raises=0)
    publish_setpoint(peer, _theta(5))
    executor.spin_once(timeout_sec=0.1)
    for k in range(1, 4):
        publish_estimate(peer, 0.001 * k, np.add(_theta(5), 0.1))
        assert spin_until(executor, lambda: len(peer.statuses) == k)
    status = peer.statuses[-1]
    assert not status.riccati_ok and status.riccati_failures == 3
    assert status.mode == ControllerStatus.MODE_FAULT
    assert 'Riccati' in status.message
    assert list(peer.commands[-1].data) == [0.0, 0.0], 'no good gain ever: safe zero torque'
