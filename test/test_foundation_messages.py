"""Our custom messages travel through rmw_fastrtps_cpp between two nodes in one executor."""
import math

import rclpy

from brachiation_common import topics
from brachiation_common.qos import LOOP_QOS
from conftest import spin_until


def test_rmw_is_fastrtps(ros_context):
    assert rclpy.get_rmw_implementation_identifier() == 'rmw_fastrtps_cpp'


def _round_trip(executor, ros_context, msg_type, topic, message):
    talker = rclpy.create_node('talker', context=ros_context)
    listener = rclpy.create_node('listener', context=ros_context)
    executor.add_node(talker)
    executor.add_node(listener)
    received = []
    publisher = talker.create_publisher(msg_type, topic, LOOP_QOS)
    listener.create_subscription(msg_type, topic, received.append, LOOP_QOS)
    assert spin_until(executor, lambda: publisher.get_subscription_count() > 0), \
        'discovery of the subscription timed out'
    publisher.publish(message)
    assert spin_until(executor, lambda: received), f'{topic}: subscribe timed out'
    return received[0]


def test_controller_status_round_trip(executor, ros_context):
    from brachiation_msgs.msg import ControllerStatus

    sent = ControllerStatus(
        mode=ControllerStatus.MODE_ACTIVE, controller_type='hinf', tick=42, riccati_ok=True,
        riccati_residual=1e-12, solve_time_us=95.0, p_min_eigenvalue=0.5, rho=2.0,
        gain=[float(i) for i in range(12)], gain_rows=2, gain_cols=6, lyapunov_value=0.25,
        effort=[1.0, -2.0], saturated=[False, True], message='ok')
    got = _round_trip(executor, ros_context, ControllerStatus, topics.CONTROLLER_STATUS, sent)
    assert got.tick == 42 and got.riccati_ok and got.controller_type == 'hinf'
    assert list(got.gain) == [float(i) for i in range(12)]
    assert (got.gain_rows, got.gain_cols) == (2, 6)
    assert list(got.saturated) == [False, True]
    assert math.isclose(got.rho, 2.0)


def test_state_estimate_round_trip(executor, ros_context):
    from brachiation_msgs.msg import StateEstimate

    sent = StateEstimate(
        name=['joint1', 'joint2', 'joint3'], position=[0.1, 0.2, 0.3], velocity=[1.0, 2.0, 3.0],
        health=StateEstimate.HEALTH_OK, healthy=True, theta=0.01, step=7,
        covariance=[1e-6] + [0.0] * 35, innovation=[0.0, 0.0, -3e-4])   # 2N x 2N, N (unbounded)
    got = _round_trip(executor, ros_context, StateEstimate, topics.STATE_ESTIMATE, sent)
    assert list(got.name) == ['joint1', 'joint2', 'joint3']
    assert list(got.velocity) == [1.0, 2.0, 3.0]
    assert got.covariance[0] == 1e-6 and len(got.covariance) == 36
    assert got.innovation[2] == -3e-4 and got.step == 7 and got.healthy
