"""planner_node over real DDS: a swing request gives the plan of the core on reference_trajectory,
starting at the estimate's stamp; a request it cannot plan is reported, nothing is published."""
import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory

from brachiation_common import topics
from brachiation_common.conversions import seconds_to_stamp, stamp_to_seconds, trajectory_points
from brachiation_common.qos import LATCHED_QOS, LOOP_QOS
from brachiation_model import JOINT_NAMES
from brachiation_msgs.msg import StateEstimate
from brachiation_planner.planner_node import PlannerNode
from brachiation_planner.planning import PlannerConfig, plan_request
from conftest import Peer, spin_until

HANGING = (math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0)


def _peer(executor, context):
    """The test peer: sends estimates and swing requests; records plans and statuses."""
    peer = Peer(executor, context, 'planner_test_peer')
    peer.trajectories = peer.record(JointTrajectory, topics.REFERENCE_TRAJECTORY, LATCHED_QOS)
    peer.statuses = peer.record(DiagnosticStatus, topics.PLANNER_STATUS, 10)
    peer.estimates = peer.publisher(StateEstimate, topics.STATE_ESTIMATE, LOOP_QOS)
    peer.requests = peer.publisher(PointStamped, topics.SWING_REQUEST, 10)
    return peer


def publish_estimate(peer, t, x, frame='gripper_a'):
    msg = StateEstimate(name=list(JOINT_NAMES), position=list(x[0::2]),
                        velocity=list(x[1::2]), healthy=True)
    msg.header.stamp = seconds_to_stamp(t)
    msg.header.frame_id = frame
    peer.estimates.publish(msg)


def request(peer, dx, dy):
    msg = PointStamped()
    msg.point.x, msg.point.y = float(dx), float(dy)
    peer.requests.publish(msg)


def _started(executor, ros_context, method):
    node = PlannerNode(context=ros_context, parameter_overrides=[
        Parameter('method', value=method)])
    executor.add_node(node)
    peer = _peer(executor, ros_context)
    assert spin_until(executor, lambda: peer.requests.get_subscription_count() > 0
                      and peer.estimates.get_subscription_count() > 0
                      and node.count_subscribers(topics.PLANNER_STATUS) > 0
                      and node.count_subscribers(topics.REFERENCE_TRAJECTORY) > 0)
    return node, peer


def test_request_before_any_estimate_is_reported(executor, ros_context):
    node, peer = _started(executor, ros_context, 'quasi_static')
    request(peer, 1.4, 0.0)
    assert spin_until(executor, lambda: peer.statuses), 'no status'
    assert peer.statuses[-1].level == DiagnosticStatus.ERROR
    assert 'no state estimate' in peer.statuses[-1].message
    assert not peer.trajectories and node.failures == 1


@pytest.mark.parametrize('method', ['quasi_static', 'collocation'])
def test_swing_request_publishes_the_cores_plan(executor, ros_context, method):
    node, peer = _started(executor, ros_context, method)
    publish_estimate(peer, 2.5, np.array(HANGING))
    assert spin_until(executor, lambda: node._estimate is not None)
    request(peer, 1.4, 0.0)
    assert spin_until(executor, lambda: peer.trajectories and peer.statuses, timeout=120.0), \
        'no trajectory'
    assert peer.statuses[-1].level == DiagnosticStatus.OK, peer.statuses[-1].message
    msg = peer.trajectories[-1]
    assert msg.header.frame_id == 'gripper_a'
    points = trajectory_points(msg, JOINT_NAMES)
    assert stamp_to_seconds(msg.header.stamp) == 2.5
    plan = plan_request(PlannerConfig(method=method), HANGING, (1.4, 0.0))
    np.testing.assert_allclose(points.times, plan.times, atol=1e-9)   # ns of a Duration
    np.testing.assert_array_equal(points.positions, plan.states[:, 0::2])
    np.testing.assert_array_equal(points.velocities, plan.states[:, 1::2])
    np.testing.assert_array_equal(points.efforts[:, :2], plan.torques)
    assert np.all(points.efforts[:, 2] == 0.0)
    assert points.accelerations is None


def test_unreachable_bar_is_reported(executor, ros_context):
    node, peer = _started(executor, ros_context, 'quasi_static')
    publish_estimate(peer, 0.1, np.array(HANGING))
    assert spin_until(executor, lambda: node._estimate is not None)
    request(peer, 5.0, 0.0)   # beyond l1 + l2 = 2 m
    assert spin_until(executor, lambda: peer.statuses)
    assert peer.statuses[-1].level == DiagnosticStatus.ERROR
    assert not peer.trajectories and node.failures == 1
