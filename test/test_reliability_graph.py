"""Graph-level reliability (issue 22), over real DDS: a garbled GripperState does not kill the
state machine, its ``planner.*`` parameters are live, a default-QoS setpoint publisher reaches the
controller, and a second writer on a single-writer topic is detected and reported."""
import math

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from brachiation_common import topics
from brachiation_common.conversions import (GRIPPER_DOUBLE_SUPPORT, GRIPPER_FALL,
                                            GRIPPER_HANGING, MessageError, gripper_reading)
from brachiation_common.qos import (LOOP_PUBLISHER_QOS, LOOP_QOS, SETPOINT_QOS, TwinDeliveries,
                                    subscribe_any_durability)
from brachiation_common.single_writer import SingleWriterCheck
from brachiation_common.writer_watch import WriterWatch
from brachiation_msgs.msg import GripperState, StateEstimate
from brachiation_planner.state_machine_node import StateMachineNode
from conftest import spin_until

BARS = [0.0, 2.0, 1.4, 2.0]


def gripper_state(**fields):
    msg = GripperState(status=GripperState.STATUS_HANGING, holding='A', bar_a=0,
                       bar_b=GripperState.NO_BAR)
    msg.pivot = [0.0, 2.0]
    for name, value in fields.items():
        setattr(msg, name, value)
    return msg


# --- one edge rule for GripperState ---------------------------------------------------------
@pytest.mark.parametrize('fields, reason', [
    ({'holding': 'C'}, 'holding'),
    ({'holding': ''}, 'holding'),
    ({'status': 7}, 'unknown gripper status'),
    ({'fallen': True}, 'contradicts'),                          # fallen while hanging
    ({'status': GripperState.STATUS_FALL}, 'contradicts'),      # a fall not marked fallen
    ({'status': GripperState.STATUS_FALL, 'fallen': True}, 'on bars'),   # a fall holding a bar
    ({'bar_a': 5}, 'outside the ladder'),
    ({'bar_b': 1}, 'contradicts'),                              # hanging, yet B on a bar
    ({'pivot': [math.nan, 2.0]}, 'pivot'),
    ({'pivot': [1e300, 2.0]}, 'pivot'),
])
def test_a_gripper_state_that_contradicts_itself_is_rejected(fields, reason):
    with pytest.raises(MessageError, match=reason):
        gripper_reading(gripper_state(**fields), bar_count=2)


def test_consistent_gripper_states_are_read():
    assert gripper_reading(gripper_state(), 2).status == GRIPPER_HANGING
    both = gripper_reading(gripper_state(status=GripperState.STATUS_DOUBLE_SUPPORT, bar_b=1), 2)
    assert both.status == GRIPPER_DOUBLE_SUPPORT and both.holding == 'A'
    fall = gripper_reading(gripper_state(status=GripperState.STATUS_FALL, fallen=True, holding='',
                                         bar_a=GripperState.NO_BAR), 2)
    assert fall.fallen and fall.status == GRIPPER_FALL


def test_state_machine_survives_garbled_gripper_states_and_ticks_on(executor, ros_context):
    machine = StateMachineNode(context=ros_context, parameter_overrides=[
        Parameter('hybrid.bars', value=BARS), Parameter('planner.method', value='quasi_static'),
        Parameter('planner.quasi_static_nodes', value=31)])
    executor.add_node(machine)
    peer = rclpy.create_node('gripper_peer', context=ros_context)
    executor.add_node(peer)
    grip_pub = peer.create_publisher(GripperState, topics.GRIPPER_STATES, LOOP_PUBLISHER_QOS)
    estimate_pub = peer.create_publisher(StateEstimate, topics.STATE_ESTIMATE,
                                         LOOP_PUBLISHER_QOS)
    setpoints = []
    peer.create_subscription(JointState, topics.SETPOINT, setpoints.append, SETPOINT_QOS)
    assert spin_until(executor, lambda: grip_pub.get_subscription_count() > 0
                      and estimate_pub.get_subscription_count() > 0)
    for garbage in (gripper_state(holding='Z'), gripper_state(status=9),
                    gripper_state(holding='A', fallen=True)):
        grip_pub.publish(garbage)
    assert spin_until(executor, lambda: machine.rejected_gripper_states == 3)
    estimate = StateEstimate(name=['joint1', 'joint2', 'joint3'],
                             position=[math.pi / 2, 0.0, 0.0], velocity=[0.0, 0.0, 0.0])
    estimate_pub.publish(estimate)        # no consistent gripper state yet: nothing to do
    grip_pub.publish(gripper_state())
    assert spin_until(executor, lambda: machine._gripper is not None)
    estimate_pub.publish(estimate)
    assert spin_until(executor, lambda: setpoints), 'the machine did not tick (no hang setpoint)'
    assert machine.phase.value == 'hang'  # a lone fallen: true did not fail the traverse


def test_planner_parameters_of_the_state_machine_take_their_dotted_names(ros_context):
    machine = StateMachineNode(context=ros_context, parameter_overrides=[
        Parameter('planner.duration', value=2.0), Parameter('planner.model.m3', value=0.7)])
    try:
        assert machine.planner_config.duration == 2.0
        assert machine.planner_config.model.m3 == 0.7
        assert machine.has_parameter('planner.duration')
        assert not machine.has_parameter('plannerduration')
    finally:
        machine.destroy_node()


# --- a default-QoS publisher reaches a latched subscription ---------------------------------
@pytest.mark.parametrize('executor_kind', ['single', 'events'])
def test_latched_and_default_publishers_both_reach_and_each_sample_once(ros_context,
                                                                      executor_kind):
    from brachiation_common.executors import make_executor

    executor = make_executor(executor_kind, ros_context)
    node = rclpy.create_node('any_durability', context=ros_context)
    executor.add_node(node)
    received = []
    latched_pub = node.create_publisher(JointState, 'setpoint', SETPOINT_QOS)
    latched_pub.publish(JointState(name=['before'], position=[1.0]))   # before the subscriber
    subscribe_any_durability(node, JointState, 'setpoint', received.append, SETPOINT_QOS)
    default_pub = node.create_publisher(JointState, 'setpoint', QoSProfile(depth=10))
    try:
        assert spin_until(executor, lambda: default_pub.get_subscription_count() == 1
                          and latched_pub.get_subscription_count() == 2)
        assert spin_until(executor, lambda: len(received) >= 1)
        for k in range(5):
            default_pub.publish(JointState(name=['plain'], position=[float(k)]))
            latched_pub.publish(JointState(name=['latched'], position=[float(k)]))
        assert spin_until(executor, lambda: len(received) >= 11)
        for _ in range(50):
            executor.spin_once(timeout_sec=0.01)
        names = [m.name[0] for m in received]
        assert names.count('before') == 1 and names.count('plain') == 5, names
        assert names.count('latched') == 5, names
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()


def test_twin_deliveries_pass_each_sample_once_and_forget_unmatched_ones():
    now = [0.0]
    twins = TwinDeliveries(window=2.0, size=3, clock=lambda: now[0])
    # a latched publisher's samples on both subscriptions, in either order
    assert [twins.first(0, b'a'), twins.first(1, b'a'), twins.first(1, b'b'),
            twins.first(0, b'b')] == [True, False, True, False]
    # a plain publisher repeating itself: every one passed on (only the other side matches)
    assert [twins.first(1, b'p') for _ in range(3)] == [True, True, True]
    now[0] = 5.0         # unmatched entries expire: a later equal sample is new again
    assert twins.first(0, b'p') is True
    for k in range(10):  # bounded memory
        twins.first(1, bytes([k]))
    assert len(twins._pending[1]) <= 3
    now[0] = 10.0        # two equal latched samples: each twin consumes one, a third is new
    assert [twins.first(0, b's'), twins.first(0, b's'), twins.first(1, b's'),
            twins.first(1, b's'), twins.first(1, b's')] == [True, True, False, False, True]


# --- duplicate writers ----------------------------------------------------------------------
def test_single_writer_check_reports_start_and_end_once():
    check = SingleWriterCheck(['/joint_states', '/cmd'], own=['/cmd'])
    assert check.update('/joint_states', ['/sim_node']) is None
    change = check.update('/joint_states', ['/sim_node', '/rogue'])
    assert change.duplicate and '/rogue' in change.message and '2 writers' in change.message
    assert check.update('/joint_states', ['/rogue', '/sim_node']) is None      # no repeat
    assert check.duplicates() == {'/joint_states': ('/rogue', '/sim_node')}
    assert not check.others_write('/cmd')
    assert check.update('/cmd', ['/controller_2']).duplicate and check.others_write('/cmd')
    assert not check.update('/joint_states', ['/sim_node']).duplicate
    assert check.duplicates() == {'/cmd': ('/controller_2',)}


def test_a_second_joint_states_writer_is_reported_in_the_log_and_diagnostics(executor,
                                                                              ros_context):
    watcher = rclpy.create_node('watcher', context=ros_context)
    watch = WriterWatch(watcher, [topics.JOINT_STATES, topics.EFFORT_COMMANDS],
                        own=[topics.EFFORT_COMMANDS], period=0.05)
    watcher.create_publisher(JointState, topics.EFFORT_COMMANDS, LOOP_QOS)   # its own
    executor.add_node(watcher)
    sensor = rclpy.create_node('sensor', context=ros_context)
    rogue = rclpy.create_node('rogue_sensor', context=ros_context)
    other_controller = rclpy.create_node('other_controller', context=ros_context)
    for node in (sensor, rogue, other_controller):
        executor.add_node(node)
    diagnostics = []
    sensor.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, diagnostics.append, 10)
    sensor.create_publisher(JointState, topics.JOINT_STATES, LOOP_PUBLISHER_QOS)
    for _ in range(30):
        executor.spin_once(timeout_sec=0.01)
    assert not watch.check.duplicates()
    rogue_pub = rogue.create_publisher(JointState, topics.JOINT_STATES, LOOP_PUBLISHER_QOS)

    def reported():
        return any(s.level == DiagnosticStatus.ERROR and '/joint_states' in s.message
                   and any('rogue_sensor' in v.value for v in s.values)
                   for d in diagnostics for s in d.status)
    assert spin_until(executor, reported), 'no ERROR on /diagnostics naming the rogue writer'
    assert not watch.others_write(topics.EFFORT_COMMANDS)
    commands = other_controller.create_publisher(JointState, topics.EFFORT_COMMANDS, LOOP_QOS)
    assert spin_until(executor, lambda: watch.others_write(topics.EFFORT_COMMANDS))
    other_controller.destroy_publisher(commands)
    rogue.destroy_publisher(rogue_pub)
    assert spin_until(executor, lambda: not watch.check.duplicates())
    assert spin_until(executor, lambda: diagnostics[-1].status[0].level == DiagnosticStatus.OK)
