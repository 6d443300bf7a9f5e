"""controller_node over real DDS (issue 22): a default-QoS (reliable, volatile) publisher of
``setpoint`` and ``reference_trajectory`` reaches it, as a latched one does, each sample once; a
second writer of its commands or of ``joint_states`` is reported on ``/diagnostics``."""
import math

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from brachiation_common import topics
from brachiation_common.conversions import joint_state_msg, seconds_to_stamp, trajectory_msg
from brachiation_common.qos import LATCHED_QOS, LOOP_PUBLISHER_QOS
from brachiation_msgs.msg import StateEstimate
from conftest import spin_until
from test_node_controller import JOINTS, _lockstep, _theta, publish_estimate, publish_setpoint

DEFAULT_QOS = QoSProfile(depth=10)   # what `ros2 topic pub` and a plain node offer


def _count_calls(node, loop_method):
    """Count the samples ``node`` hands to ``node.loop.<loop_method>`` (after twin removal)."""
    calls = []
    inner = getattr(node.loop, loop_method)

    def counted(*args, **kwargs):
        calls.append(args)
        return inner(*args, **kwargs)
    setattr(node.loop, loop_method, counted)
    return calls


def test_a_default_qos_setpoint_publisher_reaches_the_controller(executor, ros_context):
    node, peer = _lockstep(executor, ros_context)
    calls = _count_calls(node, 'on_setpoint')
    plain = peer.node.create_publisher(JointState, topics.SETPOINT, DEFAULT_QOS)
    assert spin_until(executor, lambda: plain.get_subscription_count() >= 1), \
        'the default-QoS setpoint publisher matched no subscription of the controller'
    plain.publish(joint_state_msg(JOINTS, seconds_to_stamp(0.0), _theta(5)))
    assert spin_until(executor, lambda: len(calls) == 1), 'plain setpoint never arrived'
    count = len(peer.statuses)
    publish_estimate(peer, 0.001, _theta(5))
    assert spin_until(executor, lambda: len(peer.statuses) > count), 'no tick'
    np.testing.assert_allclose(node.controller.setpoint[0::2], _theta(5))
    # the latched publisher still works, and its sample (on both subscriptions) is used once
    publish_setpoint(peer, _theta(6))
    assert spin_until(executor, lambda: len(calls) >= 2)
    for _ in range(30):
        executor.spin_once(timeout_sec=0.01)
    assert len(calls) == 2, f'{len(calls)} setpoints handled for 2 sent'
    publish_estimate(peer, 0.002, _theta(6))
    assert spin_until(executor, lambda: np.allclose(node.controller.setpoint[0::2], _theta(6)))
    assert node.rejected_messages == 0


def test_a_default_qos_reference_publisher_reaches_the_controller(executor, ros_context):
    node, peer = _lockstep(executor, ros_context)
    calls = _count_calls(node, 'on_reference')
    plain = peer.node.create_publisher(JointTrajectory, topics.REFERENCE_TRAJECTORY,
                                       DEFAULT_QOS)
    latched = peer.node.create_publisher(JointTrajectory, topics.REFERENCE_TRAJECTORY,
                                         LATCHED_QOS)
    assert spin_until(executor, lambda: plain.get_subscription_count() >= 1
                      and latched.get_subscription_count() == 2)
    publish_estimate(peer, 0.5, (math.pi / 2, 0.0, 0.0))
    assert spin_until(executor, lambda: node.loop.x_hat is not None)
    t = np.linspace(0.0, 1.0, 11)
    q = np.tile((math.pi / 2, 0.0, 0.0), (t.size, 1))
    plain.publish(trajectory_msg(JOINTS, 0.0, t, q, np.zeros_like(q)))
    assert spin_until(executor, lambda: node.controller.reference is not None), \
        'the default-QoS reference never reached the controller'
    assert node.controller.reference.start_time == 0.5 and len(calls) == 1
    latched.publish(trajectory_msg(JOINTS, 2.0, t, q, np.zeros_like(q)))
    assert spin_until(executor, lambda: node.controller.reference.start_time == 2.0)
    for _ in range(30):
        executor.spin_once(timeout_sec=0.01)
    assert len(calls) == 2 and node.rejected_messages == 0, (len(calls), node.rejected_messages)


# --- a second writer on the controller's loop topics ----------------------------------------
def test_a_second_commands_or_joint_states_writer_is_reported_by_the_controller(executor,
                                                                                ros_context,
                                                                                caplog):
    node, peer = _lockstep(executor, ros_context)
    diagnostics = peer.record(DiagnosticArray, topics.DIAGNOSTICS, 10)
    sim = rclpy.create_node('sim_node', context=ros_context)
    rogue = rclpy.create_node('rogue_controller', context=ros_context)
    for other in (sim, rogue):
        executor.add_node(other)
    sim.create_publisher(JointState, topics.JOINT_STATES, LOOP_PUBLISHER_QOS)
    ours = f'{node.get_name()}: single writers'

    def errors(topic, writer):
        return [s for d in diagnostics for s in d.status if s.name == ours
                and s.level == DiagnosticStatus.ERROR and topic in s.message
                and any(writer in v.value for v in s.values)]
    assert spin_until(executor, lambda: node.count_publishers(topics.JOINT_STATES) == 1)
    node.writer_watch.poll()
    assert not node.writer_watch.check.duplicates(), 'one writer each: no duplicate'
    commands = rogue.create_publisher(Float64MultiArray, topics.EFFORT_COMMANDS,
                                      LOOP_PUBLISHER_QOS)
    assert spin_until(executor, lambda: errors(topics.EFFORT_COMMANDS, 'rogue_controller')), \
        'no ERROR on /diagnostics naming the second controller'
    assert node.writer_watch.others_write(topics.EFFORT_COMMANDS)
    states = rogue.create_publisher(JointState, topics.JOINT_STATES, LOOP_PUBLISHER_QOS)
    assert spin_until(executor, lambda: errors(topics.JOINT_STATES, 'rogue_controller')), \
        'no ERROR on /diagnostics naming the second joint_states writer'
    estimates = rogue.create_publisher(StateEstimate, topics.STATE_ESTIMATE, LOOP_PUBLISHER_QOS)
    assert spin_until(executor, lambda: errors(topics.STATE_ESTIMATE, 'rogue_controller')), \
        'no ERROR on /diagnostics naming the second state_estimate writer'
    rogue.destroy_publisher(commands)
    rogue.destroy_publisher(states)
    rogue.destroy_publisher(estimates)
    assert spin_until(executor, lambda: not node.writer_watch.check.duplicates())
    assert spin_until(executor, lambda: any(
        s.name == ours and s.level == DiagnosticStatus.OK for s in diagnostics[-1].status))
