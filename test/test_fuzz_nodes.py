"""Fuzzing the nodes over real DDS with hypothesis: every field of every input message type.

Each node runs in this process on the test's own domain; a peer publishes hypothesis-drawn
messages (±0, subnormals, ±1e308, NaN, ±Inf, huge arrays, empty and duplicate names, stamps
anywhere) interleaved with a valid stream. After every example: the node is alive (it processed
the messages: its subscription callbacks are counted), every published command is finite and
within the torque limits, every published state is finite. After the garbage: a valid stream is
tracked again within a bounded number of messages.

Profile: as ``test_fuzz_brachiation.py`` (its harness): one example publishes a *batch* of
``BATCH`` (8) drawn messages per input, then a valid one, and waits until the node has processed
each; ``make test`` runs ``PER_INPUT`` (512) drawn messages per input of every node, derandomized
(deterministic: it cannot flake), and the counts are asserted. A random run::

    BRACHIATION_FUZZ_RANDOM=1 BRACHIATION_FUZZ_PER_INPUT=2000 .venv/bin/python -m pytest \\
        test/test_fuzz_nodes.py -q
"""
import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from brachiation_common import topics
from brachiation_common.conversions import joint_state_msg, seconds_to_stamp
from brachiation_control.controller_node import ControllerNode
from brachiation_estimator.estimator_node import EstimatorNode
from brachiation_model.paper import SETPOINT_1
from brachiation_msgs.msg import ControllerStatus, StateEstimate
from brachiation_sim.sim_node import SimNode
from conftest import spin_until
from test_fuzz_brachiation import BATCH, FUZZ, PER_INPUT, Peer, batches, count_callbacks
LIMITS = np.array([200.0, 300.0])
JOINTS = ['joint1', 'joint2', 'joint3']

# --- strategies -----------------------------------------------------------------------------
SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e308, -1e308, math.nan,
           math.inf, -math.inf, 1e306, 1000.0, -1000.0, 3.14]
floats = st.one_of(st.sampled_from(SPECIAL), st.floats(allow_nan=True, allow_infinity=True),
                   st.floats(-10.0, 10.0))
float_arrays = st.one_of(
    st.lists(floats, max_size=7),
    st.builds(lambda value, n: [value] * n, floats, st.sampled_from([0, 3, 100, 100_000])))
names = st.lists(st.sampled_from(JOINTS + ['', 'wrist', 'joint1 ', 'JOINT2']), max_size=5)
stamps = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1))


def _stamped(msg, stamp):
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    return msg


joint_states = st.builds(
    lambda n, p, v, e, stamp, frame: _stamped(
        JointState(name=n, position=p, velocity=v, effort=e), stamp),
    names, float_arrays, float_arrays, float_arrays, stamps, st.text(max_size=8))
# names and stamps that pass the name checks, with fuzzed values: the harder cases
named_joint_states = st.builds(
    lambda p, v, stamp: _stamped(JointState(name=JOINTS, position=p, velocity=v), stamp),
    st.lists(floats, min_size=3, max_size=3), st.lists(floats, min_size=3, max_size=3),
    st.one_of(stamps, st.tuples(st.integers(0, 20), st.integers(0, 999_999_999))))
estimates = st.builds(
    lambda n, p, v, cov, stamp: _stamped(StateEstimate(name=n, position=p, velocity=v,
                                                       covariance=cov, healthy=True), stamp),
    st.one_of(names, st.just(JOINTS)), float_arrays, float_arrays,
    st.lists(floats, max_size=36), st.one_of(stamps, st.tuples(st.integers(0, 20),
                                                               st.integers(0, 999_999_999))))
# names that pass, three fuzzed values each, stamps near the stream: the control law's inputs
named_estimates = st.builds(
    lambda p, v, stamp: _stamped(StateEstimate(name=JOINTS, position=p, velocity=v,
                                               healthy=True), stamp),
    st.lists(floats, min_size=3, max_size=3), st.lists(floats, min_size=3, max_size=3),
    st.one_of(stamps, st.tuples(st.integers(0, 20), st.integers(0, 999_999_999))))
dimensions = st.lists(st.builds(MultiArrayDimension, label=st.text(max_size=4),
                                size=st.integers(0, 2**32 - 1), stride=st.integers(0, 2**32 - 1)),
                      max_size=3)
commands = st.builds(lambda data, dims, offset: _command(data, dims, offset), float_arrays,
                     dimensions, st.integers(0, 2**32 - 1))


def _command(data, dims, offset):
    msg = Float64MultiArray(data=data)
    msg.layout.dim, msg.layout.data_offset = dims, offset
    return msg


# --- harness --------------------------------------------------------------------------------
def _finite(values):
    return all(math.isfinite(v) for v in values)


def _commands_safe(commands):
    return all(len(c.data) == 2 and _finite(c.data) and np.all(np.abs(c.data) <= LIMITS)
               for c in commands)


# --- controller_node ------------------------------------------------------------------------
def test_fuzz_controller_node(executor, ros_context):
    # approach_shaping off: the recovery check below pins the feedback law at a fixed step (the
    # clipped 0.05 rad error), not an approach plan's reference
    node = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter('tick_mode', value='on_estimate'), Parameter('approach_shaping', value=False)])
    executor.add_node(node)
    estimate_calls = count_callbacks(node, topics.STATE_ESTIMATE)
    setpoint_calls = count_callbacks(node, topics.SETPOINT)
    peer = Peer(executor, ros_context)
    estimate_pub = peer.publisher(StateEstimate, topics.STATE_ESTIMATE)
    setpoint_pub = peer.publisher(JointState, topics.SETPOINT)   # plain (volatile): 1 callback
    commands = peer.record(Float64MultiArray, topics.EFFORT_COMMANDS)
    statuses = peer.record(ControllerStatus, topics.CONTROLLER_STATUS)
    assert spin_until(executor, lambda: estimate_pub.get_subscription_count() > 0
                      and setpoint_pub.get_subscription_count() > 0)
    clock = [0.0]

    def valid_estimate():
        clock[0] += 0.001
        return joint_state_like(StateEstimate, clock[0], np.add(SETPOINT_1, 0.05))

    @FUZZ
    @given(garbage=batches(st.one_of(estimates, named_estimates)), setpoints=batches(joint_states))
    def example(garbage, setpoints):
        peer.send_batch(estimate_pub, garbage, estimate_calls)
        peer.send_batch(setpoint_pub, setpoints, setpoint_calls)
        peer.send_batch(estimate_pub, [valid_estimate()], estimate_calls)
        assert _commands_safe(commands), commands[-5:]
        assert all(_finite(s.effort) for s in statuses)

    example()
    assert peer.sent[topics.SETPOINT] >= PER_INPUT
    assert peer.sent[topics.STATE_ESTIMATE] >= PER_INPUT + PER_INPUT // BATCH
    # the garbage stops: a valid stream (and setpoint) is tracked again within a bounded count
    peer.send_batch(setpoint_pub, [joint_state_msg(JOINTS, seconds_to_stamp(0.0), SETPOINT_1)],
                    setpoint_calls)
    for _ in range(2 * node.loop.guard.limits.reanchor_count):
        peer.send_batch(estimate_pub, [valid_estimate()], estimate_calls)
    assert spin_until(executor, lambda: statuses and abs(
        statuses[-1].header.stamp.sec + statuses[-1].header.stamp.nanosec * 1e-9 - clock[0])
        < 1e-6), 'the valid stream is not tracked again'
    last = statuses[-1]
    assert last.mode == ControllerStatus.MODE_ACTIVE, last.message
    np.testing.assert_allclose(last.tracking_error[0::2], 0.05, atol=1e-9)
    assert _commands_safe(commands)


def joint_state_like(msg_type, t, positions, velocities=(0.0, 0.0, 0.0)):
    msg = msg_type(name=list(JOINTS), position=[float(v) for v in positions],
                   velocity=[float(v) for v in velocities])
    msg.header.stamp = seconds_to_stamp(t)
    return msg


# --- estimator_node -------------------------------------------------------------------------
def test_fuzz_estimator_node(executor, ros_context):
    node = EstimatorNode(context=ros_context)
    executor.add_node(node)
    measurement_calls = count_callbacks(node, topics.JOINT_STATES)
    command_calls = count_callbacks(node, topics.EFFORT_COMMANDS)
    peer = Peer(executor, ros_context)
    measurement_pub = peer.publisher(JointState, topics.JOINT_STATES)
    command_pub = peer.publisher(Float64MultiArray, topics.EFFORT_COMMANDS)
    outputs = peer.record(StateEstimate, topics.STATE_ESTIMATE)
    joints = peer.record(JointState, topics.ESTIMATED_JOINT_STATES)
    assert spin_until(executor, lambda: measurement_pub.get_subscription_count() > 0
                      and command_pub.get_subscription_count() > 0)
    clock = [0.0]

    def valid_measurement():
        clock[0] += 0.001
        return joint_state_like(JointState, clock[0], SETPOINT_1, ())

    @FUZZ
    @given(garbage=batches(st.one_of(joint_states, named_joint_states)),
           garbage_commands=batches(commands))
    def example(garbage, garbage_commands):
        peer.send_batch(measurement_pub, garbage, measurement_calls)
        peer.send_batch(command_pub, garbage_commands, command_calls)
        peer.send_batch(measurement_pub, [valid_measurement()], measurement_calls)
        for estimate in outputs:
            assert _finite(estimate.position) and _finite(estimate.velocity)
            assert _finite(estimate.covariance) and _finite(estimate.innovation)
        assert all(_finite(j.position) and _finite(j.velocity) for j in joints)

    example()
    assert peer.sent[topics.EFFORT_COMMANDS] >= PER_INPUT
    assert peer.sent[topics.JOINT_STATES] >= PER_INPUT
    peer.send_batch(command_pub, [Float64MultiArray(data=[0.0, 0.0])], command_calls)
    for _ in range(2 * node.estimator.config.reanchor_count):
        peer.send_batch(measurement_pub, [valid_measurement()], measurement_calls)
    assert spin_until(executor, lambda: outputs and abs(
        outputs[-1].header.stamp.sec + outputs[-1].header.stamp.nanosec * 1e-9 - clock[0])
        < 1e-6), 'the valid stream is not tracked again'
    np.testing.assert_allclose(outputs[-1].position, SETPOINT_1, atol=0.05)


# --- sim_node -------------------------------------------------------------------------------
def test_fuzz_sim_node(executor, ros_context):
    node = SimNode(context=ros_context, parameter_overrides=[
        Parameter('time_mode', value='lockstep'), Parameter('markers.enabled', value=False)])
    executor.add_node(node)
    command_calls = count_callbacks(node, topics.EFFORT_COMMANDS)
    peer = Peer(executor, ros_context)
    command_pub = peer.publisher(Float64MultiArray, topics.EFFORT_COMMANDS)
    measured = peer.record(JointState, topics.JOINT_STATES)
    truth = peer.record(JointState, topics.GROUND_TRUTH)
    assert spin_until(executor, lambda: command_pub.get_subscription_count() > 0)

    @FUZZ
    @given(garbage=batches(commands))
    def example(garbage):
        peer.send_batch(command_pub, garbage + [Float64MultiArray(data=[0.0, 0.0])],
                        command_calls)
        assert all(_finite(m.position) for m in measured)
        for m in truth:
            assert _finite(m.position) and _finite(m.velocity) and _finite(m.effort)
            assert np.all(np.abs(m.effort[:2]) <= LIMITS)

    example()
    assert peer.sent[topics.EFFORT_COMMANDS] >= PER_INPUT
    steps = node.sim.steps
    for _ in range(5):
        peer.send_batch(command_pub, [Float64MultiArray(data=[1.0, -1.0])], command_calls)
    assert node.sim.steps == steps + 5 and node.sim.applied_torque.tolist() == [1.0, -1.0]
    assert spin_until(executor, lambda: list(truth[-1].effort) == [1.0, -1.0, 0.0])
