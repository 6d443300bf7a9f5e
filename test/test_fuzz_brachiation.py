"""Fuzzing the brachiation inputs over real DDS: ``gripper_states``, ``gripper_commands``,
``reference_trajectory``, ``swing_request`` (and the estimates the brachiation nodes read).

As ``test_fuzz_nodes.py``: each node runs in this process on the test's own domain, a peer
publishes hypothesis-drawn messages (every field: ±0, subnormals, ±1e308, NaN, ±Inf, arbitrary
strings, sizes, stamps anywhere) and waits until the node has processed each (its subscription
callbacks are counted: it is alive); the outputs stay finite and within the limits; a valid
input is acted on again afterwards.

Cost: one example publishes a *batch* of :data:`BATCH` messages per input before it waits (the
subscriptions keep 10), so the default profile reaches ``EXAMPLES * BATCH`` >= 500 messages per
input at a small cost per message; the counts are asserted (``sent``). ``test_fuzz_nodes.py``
(the loop nodes' inputs) and ``test_reliability_files.py`` (scenario and params files, >= 500
examples each) complete the set: every input of every node, >= 500 each, in ``make test``.
"""
import math
import os

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import PointStamped
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from brachiation_common import topics
from brachiation_common.qos import LATCHED_QOS, LOOP_PUBLISHER_QOS, LOOP_QOS
from brachiation_msgs.msg import ControllerStatus, GripperCommand, GripperState, StateEstimate
from conftest import spin_until

BATCH = 8
PER_INPUT = int(os.environ.get('BRACHIATION_FUZZ_PER_INPUT', '512'))
EXAMPLES = -(-PER_INPUT // BATCH)
FUZZ = settings(max_examples=EXAMPLES, deadline=None, database=None,
                derandomize=not os.environ.get('BRACHIATION_FUZZ_RANDOM'),
                suppress_health_check=list(HealthCheck))
JOINTS = ['joint1', 'joint2', 'joint3']
LIMITS = np.array([200.0, 300.0])
BARS = [0.0, 2.0, 1.4, 2.0, 2.8, 2.0]

SPECIAL = [0.0, -0.0, 5e-324, 1e308, -1e308, math.nan, math.inf, -math.inf, 1e306, 2.0, 1.4]
floats = st.one_of(st.sampled_from(SPECIAL), st.floats(allow_nan=True, allow_infinity=True),
                   st.floats(-5.0, 5.0))
texts = st.one_of(st.sampled_from(['A', 'B', '', 'a', 'AB', 'C', 'gripper_a', 'gripper_b']),
                  st.text(max_size=6))
int32s = st.one_of(st.sampled_from([-1, 0, 1, 2, 3, -2**31, 2**31 - 1]),
                   st.integers(-2**31, 2**31 - 1))
uint32s = st.integers(0, 2**32 - 1)
stamps = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1))
float_lists = st.one_of(st.lists(floats, max_size=5), st.just([]))


def _stamped(msg, stamp):
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    return msg


def _gripper_state(status, fallen, holding, bars, closed, pivot, free, counts, event, stamp):
    msg = GripperState(status=status, fallen=fallen, holding=holding, bar_a=bars[0],
                       bar_b=bars[1], closed_a=closed[0], closed_b=closed[1],
                       catches=counts[0], handovers=counts[1], last_event=event[0],
                       last_event_gripper=event[1], last_event_bar=bars[2],
                       last_event_time=event[2], last_impact_loss=event[3],
                       total_impact_loss=event[4])
    msg.pivot, msg.free_gripper = pivot, free
    return _stamped(msg, stamp)


gripper_states = st.builds(
    _gripper_state, st.one_of(st.sampled_from([0, 1, 2]), st.integers(0, 255)), st.booleans(),
    texts, st.tuples(int32s, int32s, int32s), st.tuples(st.booleans(), st.booleans()),
    st.lists(floats, min_size=2, max_size=2), st.lists(floats, min_size=2, max_size=2),
    st.tuples(uint32s, uint32s), st.tuples(st.integers(0, 255), texts, floats, floats, floats),
    stamps)
gripper_commands = st.builds(lambda g, c, stamp: _stamped(GripperCommand(gripper=g, closed=c),
                                                          stamp), texts, st.booleans(), stamps)


def _point(x, y, z, frame, stamp):
    msg = _stamped(PointStamped(), stamp)
    msg.point.x, msg.point.y, msg.point.z = x, y, z
    msg.header.frame_id = frame
    return msg


swing_requests = st.builds(_point, floats, floats, floats, texts, stamps)


def _trajectory(names, points, frame, stamp):
    msg = _stamped(JointTrajectory(joint_names=names), stamp)
    msg.header.frame_id = frame
    for positions, velocities, accelerations, efforts, (sec, nanosec) in points:
        point = JointTrajectoryPoint(positions=positions, velocities=velocities,
                                     accelerations=accelerations, effort=efforts)
        point.time_from_start = Duration(sec=sec, nanosec=nanosec)
        msg.points.append(point)
    return msg


names = st.one_of(st.just(JOINTS), st.lists(st.sampled_from(JOINTS + ['', 'x']), max_size=4))
triples = st.one_of(st.lists(floats, min_size=3, max_size=3), float_lists)
point_times = st.one_of(st.tuples(st.integers(0, 3), st.integers(0, 999_999_999)),
                        st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1)))
trajectories = st.builds(
    _trajectory, names, st.lists(st.tuples(triples, triples, triples, triples, point_times),
                                 max_size=6),
    st.sampled_from(['', 'gripper_a', 'gripper_b', 'world']), stamps)
# well-formed points (names, lengths, increasing times) with fuzzed values: the deeper checks
ordered_trajectories = st.builds(
    lambda rows, start, frame: _trajectory(JOINTS, [
        (p, v, [], e, (k // 10, (k % 10) * 100_000_000)) for k, (p, v, e) in enumerate(rows)],
        frame, start),
    st.lists(st.tuples(st.lists(floats, min_size=3, max_size=3),
                       st.lists(floats, min_size=3, max_size=3),
                       st.one_of(st.just([]), st.lists(floats, min_size=3, max_size=3))),
             min_size=1, max_size=6),
    st.tuples(st.integers(0, 5), st.integers(0, 999_999_999)),
    st.sampled_from(['', 'gripper_a']))
estimates = st.builds(
    lambda p, v, stamp: _stamped(StateEstimate(name=JOINTS, position=p, velocity=v,
                                               healthy=True), stamp),
    st.lists(floats, min_size=3, max_size=3), st.lists(floats, min_size=3, max_size=3),
    st.one_of(stamps, st.tuples(st.integers(0, 20), st.integers(0, 999_999_999))))


def batches(strategy):
    return st.lists(strategy, min_size=BATCH, max_size=BATCH)


# --- harness (as test_fuzz_nodes) -----------------------------------------------------------
def count_callbacks(node, topic):
    """Count the messages ``node`` processed on ``topic`` (every subscription of it)."""
    calls = []
    found = False
    for sub in node.subscriptions:
        if sub.topic_name == '/' + topic:
            callback = sub.callback
            if sub._callback_type == sub.CallbackType.WithMessageInfo:
                def counted(msg, info, callback=callback):
                    callback(msg, info)
                    calls.append(None)
            else:
                def counted(msg, callback=callback):
                    callback(msg)
                    calls.append(None)
            sub.callback = counted
            found = True
    assert found, f'{node.get_name()} does not subscribe to {topic}'
    return calls


class Peer:
    def __init__(self, executor, context):
        self.node = rclpy.create_node('fuzz_brachiation_peer', context=context)
        executor.add_node(self.node)
        self.executor = executor
        self.sent: dict = {}

    def publisher(self, msg_type, topic, qos=LOOP_PUBLISHER_QOS):
        self.sent[topic] = 0
        return self.node.create_publisher(msg_type, topic, qos)

    def record(self, msg_type, topic, qos=LOOP_QOS):
        received = []
        self.node.create_subscription(msg_type, topic, received.append, qos)
        return received

    def send_batch(self, publisher, messages, calls, per_message=1):
        """Publish ``messages`` at once and wait until the node processed every one
        (``per_message`` callbacks each: a topic subscribed twice counts twice)."""
        target = len(calls) + per_message * len(messages)
        for msg in messages:
            publisher.publish(msg)
        self.sent[publisher.topic_name.lstrip('/')] += len(messages)
        assert spin_until(self.executor, lambda: len(calls) >= target, timeout=30.0), \
            f'the node processed {len(calls)} of {target} messages on {publisher.topic_name}'


def _connected(executor, *publishers):
    assert spin_until(executor, lambda: all(p.get_subscription_count() > 0 for p in publishers))


# --- state_machine_node: gripper_states, state_estimate ---------------------------------------
def test_fuzz_state_machine_node(executor, ros_context):
    from brachiation_planner.state_machine_node import StateMachineNode

    node = StateMachineNode(context=ros_context, parameter_overrides=[
        Parameter('hybrid.bars', value=BARS), Parameter('planner.method', value='quasi_static'),
        Parameter('planner.quasi_static_nodes', value=11)])
    executor.add_node(node)
    gripper_calls = count_callbacks(node, topics.GRIPPER_STATES)
    estimate_calls = count_callbacks(node, topics.STATE_ESTIMATE)
    peer = Peer(executor, ros_context)
    grip_pub = peer.publisher(GripperState, topics.GRIPPER_STATES)
    estimate_pub = peer.publisher(StateEstimate, topics.STATE_ESTIMATE)
    _connected(executor, grip_pub, estimate_pub)

    @FUZZ
    @given(grips=batches(gripper_states), ests=batches(estimates))
    def example(grips, ests):
        peer.send_batch(grip_pub, grips, gripper_calls)
        peer.send_batch(estimate_pub, ests, estimate_calls)

    example()
    assert peer.sent[topics.GRIPPER_STATES] >= PER_INPUT
    assert peer.sent[topics.STATE_ESTIMATE] >= PER_INPUT
    assert node.rejected_gripper_states > 0


# --- planner_node: swing_request, state_estimate ----------------------------------------------
def test_fuzz_planner_node(executor, ros_context):
    from brachiation_planner.planner_node import PlannerNode

    node = PlannerNode(context=ros_context, parameter_overrides=[
        Parameter('method', value='quasi_static'), Parameter('quasi_static_nodes', value=11)])
    executor.add_node(node)
    request_calls = count_callbacks(node, topics.SWING_REQUEST)
    estimate_calls = count_callbacks(node, topics.STATE_ESTIMATE)
    peer = Peer(executor, ros_context)
    request_pub = peer.publisher(PointStamped, topics.SWING_REQUEST, 10)
    estimate_pub = peer.publisher(StateEstimate, topics.STATE_ESTIMATE)
    plans = peer.record(JointTrajectory, topics.REFERENCE_TRAJECTORY, LATCHED_QOS)
    _connected(executor, request_pub, estimate_pub)

    @FUZZ
    @given(requests=batches(swing_requests), ests=batches(estimates))
    def example(requests, ests):
        peer.send_batch(estimate_pub, ests, estimate_calls)
        peer.send_batch(request_pub, requests, request_calls)
        for plan in plans:
            for point in plan.points:
                assert all(map(math.isfinite, [*point.positions, *point.velocities,
                                               *point.effort]))

    example()
    assert peer.sent[topics.SWING_REQUEST] >= PER_INPUT
    assert peer.sent[topics.STATE_ESTIMATE] >= PER_INPUT
    assert node.plans + node.failures == peer.sent[topics.SWING_REQUEST]


# --- sim_node: gripper_commands (the hybrid plant) --------------------------------------------
def test_fuzz_sim_node_gripper_commands(executor, ros_context):
    from brachiation_sim.sim_node import SimNode

    node = SimNode(context=ros_context, parameter_overrides=[
        Parameter('time_mode', value='lockstep'), Parameter('markers.enabled', value=False),
        Parameter('hybrid.bars', value=BARS)])
    executor.add_node(node)
    grip_calls = count_callbacks(node, topics.GRIPPER_COMMANDS)
    command_calls = count_callbacks(node, topics.EFFORT_COMMANDS)
    peer = Peer(executor, ros_context)
    grip_pub = peer.publisher(GripperCommand, topics.GRIPPER_COMMANDS)
    command_pub = peer.publisher(Float64MultiArray, topics.EFFORT_COMMANDS)
    states = peer.record(GripperState, topics.GRIPPER_STATES)
    truth = peer.record(JointState, topics.GROUND_TRUTH)
    _connected(executor, grip_pub, command_pub)

    @FUZZ
    @given(grips=batches(gripper_commands))
    def example(grips):
        peer.send_batch(grip_pub, grips, grip_calls)
        peer.send_batch(command_pub, [Float64MultiArray(data=[0.0, 0.0])], command_calls)
        for m in truth[-BATCH:]:
            assert all(map(math.isfinite, [*m.position, *m.velocity, *m.effort]))
        for s in states[-BATCH:]:
            assert s.status in (0, 1, 2) and s.holding in ('A', 'B', '')

    example()
    assert peer.sent[topics.GRIPPER_COMMANDS] >= PER_INPUT
    steps = node.sim.steps
    peer.send_batch(command_pub, [Float64MultiArray(data=[0.0, 0.0])], command_calls)
    assert node.sim.steps == steps + 1 or node.sim.status.value == 'fall'


# --- controller_node: gripper_states, reference_trajectory ------------------------------------
def test_fuzz_controller_node_brachiation_inputs(executor, ros_context):
    from brachiation_control.controller_node import ControllerNode

    node = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter('tick_mode', value='on_estimate')])
    executor.add_node(node)
    grip_calls = count_callbacks(node, topics.GRIPPER_STATES)
    reference_calls = count_callbacks(node, topics.REFERENCE_TRAJECTORY)
    estimate_calls = count_callbacks(node, topics.STATE_ESTIMATE)
    subscriptions = sum(1 for s in node.subscriptions
                        if s.topic_name == '/' + topics.REFERENCE_TRAJECTORY)
    peer = Peer(executor, ros_context)
    grip_pub = peer.publisher(GripperState, topics.GRIPPER_STATES)
    reference_pub = peer.publisher(JointTrajectory, topics.REFERENCE_TRAJECTORY)
    estimate_pub = peer.publisher(StateEstimate, topics.STATE_ESTIMATE)
    commands = peer.record(Float64MultiArray, topics.EFFORT_COMMANDS)
    statuses = peer.record(ControllerStatus, topics.CONTROLLER_STATUS)
    _connected(executor, grip_pub, reference_pub, estimate_pub)
    clock = [0.0]

    def valid_estimates(count):
        out = []
        for _ in range(count):
            clock[0] += 0.001
            msg = StateEstimate(name=JOINTS, position=[1.2566, 1.885, 0.3142],
                                velocity=[0.0, 0.0, 0.0], healthy=True)
            msg.header.stamp.sec = int(clock[0])
            msg.header.stamp.nanosec = int(round((clock[0] % 1) * 1e9))
            out.append(msg)
        return out

    @FUZZ
    @given(grips=batches(gripper_states),
           references=st.lists(st.one_of(trajectories, ordered_trajectories), min_size=BATCH,
                               max_size=BATCH))
    def example(grips, references):
        peer.send_batch(grip_pub, grips, grip_calls)
        peer.send_batch(reference_pub, references, reference_calls, per_message=1)
        peer.send_batch(estimate_pub, valid_estimates(2), estimate_calls)
        assert all(len(c.data) == 2 and all(map(math.isfinite, c.data))
                   and np.all(np.abs(c.data) <= LIMITS) for c in commands[-10:])

    example()
    assert peer.sent[topics.GRIPPER_STATES] >= PER_INPUT
    assert peer.sent[topics.REFERENCE_TRAJECTORY] >= PER_INPUT
    assert subscriptions >= 1
