"""The hybrid plant through the nodes over DDS: catch, hand-over and fall.

sim_node (``hybrid.bars``), estimator_node and controller_node run lockstep in one executor; a
peer sends grip commands. The robot starts at rest with gripper A on bar 0 and the free gripper B
on bar 1: closing B catches it, opening A hands the model over to B (joint_states switch frames;
the estimator carries its estimate over, the controller holds the same physical pose), opening B
as well is a fall: reported on gripper_states, and the controller commands zero torque.
"""
import math

import numpy as np
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from brachiation_common import topics
from brachiation_common.qos import LOOP_QOS, SETPOINT_QOS
from brachiation_control.controller_node import ControllerNode
from brachiation_estimator.estimator_node import EstimatorNode
from brachiation_model.angles import wrap_angle
from brachiation_model.hybrid import handover_state
from brachiation_msgs.msg import ControllerStatus, GripperCommand, GripperState, StateEstimate
from brachiation_sim.sim_node import SimNode
from conftest import Peer, spin_until

POSE = (math.pi / 4, -math.pi / 2, math.pi / 4)      # tip of link 2 level with the pivot
BARS = [0.0, 2.0, math.sqrt(2.0), 2.0]               # bar 0 = pivot (0, l1 + l2), bar 1 at B


def _peer(executor, context):
    """The test peer: sends grips and setpoints; records the graph's outputs."""
    peer = Peer(executor, context, 'hybrid_test_peer')
    peer.grips = peer.publisher(GripperCommand, topics.GRIPPER_COMMANDS, LOOP_QOS)
    peer.setpoints = peer.publisher(JointState, topics.SETPOINT, SETPOINT_QOS)
    peer.states = peer.record(GripperState, topics.GRIPPER_STATES)
    peer.statuses = peer.record(ControllerStatus, topics.CONTROLLER_STATUS)
    peer.commands = peer.record(Float64MultiArray, topics.EFFORT_COMMANDS)
    peer.truth = peer.record(JointState, topics.GROUND_TRUTH)
    peer.estimates = peer.record(StateEstimate, topics.STATE_ESTIMATE)
    return peer


def grip(peer, gripper, closed):
    peer.grips.publish(GripperCommand(gripper=gripper, closed=closed))


def _stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def test_catch_handover_and_fall_through_the_nodes(executor, ros_context):
    x0 = [POSE[0], 0.0, POSE[1], 0.0, POSE[2], 0.0]
    peer = _peer(executor, ros_context)
    controller = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter('tick_mode', value='on_estimate'),
        Parameter('default_setpoint', value=list(POSE))])
    estimator = EstimatorNode(context=ros_context)
    for node in (controller, estimator):
        executor.add_node(node)
    # the other nodes first: the simulator starts publishing as soon as it exists
    assert spin_until(executor, lambda: controller.count_publishers(topics.STATE_ESTIMATE) > 0
                      and estimator.count_publishers(topics.EFFORT_COMMANDS) > 0)
    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter('time_mode', value='lockstep'), Parameter('initial_state', value=x0),
        Parameter('hybrid.bars', value=BARS), Parameter('markers.enabled', value=False)])
    executor.add_node(sim)
    assert spin_until(executor, lambda: sim.sim.time > 0.2, timeout=30.0), 'loop not running'
    assert peer.states and peer.states[-1].holding == 'A' and peer.states[-1].bar_a == 0
    assert peer.states[-1].bar_b == GripperState.NO_BAR and not peer.states[-1].fallen

    grip(peer, 'B', True)
    assert spin_until(executor, lambda: peer.states[-1].catches == 1, timeout=30.0), \
        f'no catch: free gripper at {list(peer.states[-1].free_gripper)}'
    state = peer.states[-1]
    assert state.status == GripperState.STATUS_DOUBLE_SUPPORT and state.bar_b == 1
    assert state.last_event == GripperState.EVENT_CATCH and state.last_impact_loss >= 0.0

    # a setpoint for after the hand-over, in gripper B's frame: held until the estimates switch
    mapped = handover_state(np.array(x0))[0::2]
    after_handover = mapped + (0.01, 0.0, -0.01)        # still a passive equilibrium
    setpoint = JointState(name=['joint1', 'joint2', 'joint3'], position=list(after_handover))
    setpoint.header.frame_id = 'gripper_b'
    peer.setpoints.publish(setpoint)
    assert spin_until(executor, lambda: 'gripper_b' in controller.loop.frame_pending)
    np.testing.assert_allclose(controller.controller.setpoint[0::2], POSE)
    grip(peer, 'A', False)
    assert spin_until(executor, lambda: peer.states[-1].handovers == 1, timeout=30.0)
    handover_time = _stamp(peer.states[-1])
    assert peer.states[-1].holding == 'B' and peer.states[-1].bar_a == GripperState.NO_BAR
    t_end = handover_time + 0.5
    assert spin_until(executor, lambda: sim.sim.time > t_end, timeout=60.0)
    # after the hand-over everything is in gripper B's frame: the estimate follows the truth,
    # and the controller holds the same physical pose (mapped to the new frame)
    after = [m for m in peer.truth if _stamp(m) > handover_time + 0.1]
    assert after and all(m.header.frame_id == 'gripper_b' for m in after)
    # the target: the setpoint itself, or the end of the approach to it still being followed
    # (approach shaping, on by default: a rest-to-rest plan of at least approach_min_time)
    approach = controller.controller.approach
    target = controller.controller.setpoint if approach is None else \
        approach.sample(approach.end_time)[0]
    np.testing.assert_allclose(target[0::2], after_handover, atol=1e-12)
    for m in after:
        error = [wrap_angle(v) for v in np.subtract(m.position, mapped)]
        assert np.max(np.abs(error)) < 0.05, (m.position, mapped)
    truth = {_stamp(m): np.array(m.position) for m in after}
    estimates = [e for e in peer.estimates if _stamp(e) in truth]
    assert estimates and all(e.header.frame_id == 'gripper_b' for e in estimates)
    worst = max(np.max(np.abs([wrap_angle(v) for v in np.subtract(e.position, truth[_stamp(e)])]))
                for e in estimates)
    assert worst < 1e-2, worst
    active = [s for s in peer.statuses if _stamp(s) > handover_time]
    assert active and all(s.mode == ControllerStatus.MODE_ACTIVE for s in active)
    assert not peer.states[-1].fallen

    # both grippers open: a fall, and zero torque from the controller
    grip(peer, 'B', False)
    assert spin_until(executor, lambda: peer.states[-1].fallen, timeout=30.0)
    fall_time = _stamp(peer.states[-1])
    assert peer.states[-1].last_event == GripperState.EVENT_FALL
    assert spin_until(executor, lambda: any(
        s.mode == ControllerStatus.MODE_FAULT and _stamp(s) >= fall_time + 0.01
        for s in peer.statuses), timeout=30.0), 'no fault status after the fall'
    late = [s for s in peer.statuses if _stamp(s) >= fall_time + 0.01]
    assert all(s.mode == ControllerStatus.MODE_FAULT and list(s.effort) == [0.0, 0.0]
               for s in late)
    assert 'fell' in late[-1].message
    count = len(peer.commands)
    assert spin_until(executor, lambda: len(peer.commands) > count + 5, timeout=30.0)
    assert all(list(c.data) == [0.0, 0.0] for c in peer.commands[count:])
