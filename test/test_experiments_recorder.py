"""BagRecorder over real DDS: every message recorded with its field values (MCAP and sqlite3),
and the ``brachiation-record`` CLI closing a readable bag on SIGINT / SIGTERM."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
from brachiation_msgs.msg import ControllerStatus
from sensor_msgs.msg import JointState
from std_msgs.msg import Int64

from brachiation_common import topics
from brachiation_common.qos import LOOP_QOS
from brachiation_experiments.bagio import read_messages
from brachiation_experiments.recorder import BagRecorder
from conftest import spin_until

TOPIC_TYPES = {topics.JOINT_STATES: 'sensor_msgs/msg/JointState',
               topics.CONTROLLER_STATUS: 'brachiation_msgs/msg/ControllerStatus'}
N_JOINT_STATES, N_STATUS = 40, 15


def joint_state(k):
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1000 + k, 1000 * k + 7
    msg.header.frame_id = 'world'
    msg.name = ['joint1', 'joint2', 'joint3']
    msg.position = [0.1 * k, -0.2 * k, 1e-9 * k]
    msg.velocity = [0.5, k * 1.5, -3.0] if k % 2 else []
    msg.effort = [k * 10.0, -k * 20.0, 0.0] if k % 3 == 0 else []  # mostly empty, as measured
    return msg


def controller_status(m):
    msg = ControllerStatus()
    msg.header.stamp.sec, msg.header.stamp.nanosec = m // 1000, (m % 1000) * 1_000_000
    msg.mode = ControllerStatus.MODE_ACTIVE if m % 4 else ControllerStatus.MODE_FAULT
    msg.controller_type = 'hinf'
    msg.tick = 2**40 + m
    msg.riccati_ok = bool(m % 4)
    msg.gain_reused = not msg.riccati_ok
    msg.riccati_failures = m // 4
    msg.riccati_residual = 1e-13 * (m + 1)
    msg.solve_time_us = 123.25 + m
    msg.solver_iterations = m % 3
    msg.p_min_eigenvalue = 0.5 / (m + 1)
    msg.rho = 2.5
    msg.gain = [float(i) + 0.01 * m for i in range(12)]
    msg.gain_rows, msg.gain_cols = 2, 6
    msg.lyapunov_value = 0.25 * m
    msg.tracking_error = [1e-3 * i * m for i in range(6)]
    msg.effort_unclipped = [250.0, -m * 1.0]
    msg.effort = [200.0, -m * 1.0] if m % 2 else []   # an empty float64[] near the end
    msg.saturated = [True, False] if m % 2 else []
    msg.message = f'tick {m}' if m % 5 else ''
    return msg


def assert_same(expected, actual, where='msg'):
    """An rclpy message equals the rosbags message read back, field by field (recursively)."""
    if hasattr(expected, 'get_fields_and_field_types'):
        for field in expected.get_fields_and_field_types():
            assert_same(getattr(expected, field), getattr(actual, field), f'{where}.{field}')
    elif isinstance(expected, (str, bool, int, float)):
        assert actual == expected, f'{where}: {actual!r} != {expected!r}'
    else:
        np.testing.assert_array_equal(np.asarray(actual), np.asarray(expected), err_msg=where)
        assert len(actual) == len(expected), where


@pytest.mark.parametrize('storage, discover', [('mcap', False), ('sqlite3', True)],
                         ids=['mcap-given-types', 'sqlite3-discovered-types'])
def test_recorder_writes_every_message_with_its_fields(tmp_path, ros_context, executor, storage,
                                                       discover):
    bag = tmp_path / 'bag'
    peer = rclpy.create_node('recorder_test_peer', context=ros_context)
    executor.add_node(peer)
    publishers = {topics.JOINT_STATES: peer.create_publisher(JointState, topics.JOINT_STATES,
                                                             LOOP_QOS),
                  topics.CONTROLLER_STATUS: peer.create_publisher(
                      ControllerStatus, topics.CONTROLLER_STATUS, LOOP_QOS)}
    recorder = BagRecorder(bag, list(TOPIC_TYPES) if discover else dict(TOPIC_TYPES), storage,
                           context=ros_context)
    executor.add_node(recorder)
    try:
        if discover:
            assert spin_until(executor, lambda: not recorder.discover()), 'topics not discovered'
        assert spin_until(executor, lambda: all(
            p.get_subscription_count() > 0 for p in publishers.values()) and len(
            list(recorder.subscriptions)) == 2 and all(
            s.get_publisher_count() > 0 for s in recorder.subscriptions)), 'no match'
        sent = {topics.JOINT_STATES: [joint_state(k) for k in range(N_JOINT_STATES)],
                topics.CONTROLLER_STATUS: [controller_status(m) for m in range(N_STATUS)]}
        for topic, messages in sent.items():
            name = '/' + topic
            for k, msg in enumerate(messages):
                publishers[topic].publish(msg)
                assert spin_until(executor, lambda: recorder.counts[name] >= k + 1,
                                  timeout=5.0), f'{topic} message {k} not recorded'
        assert recorder.counts == {'/joint_states': N_JOINT_STATES,
                                   '/controller_status': N_STATUS}
    finally:
        recorder.close()
    recorder.close()  # safe twice

    read = {'/joint_states': [], '/controller_status': []}
    times = []
    for topic, receive_time, msg in read_messages(bag):
        read[topic].append(msg)
        times.append(receive_time)
    assert times == sorted(times)
    for topic, messages in sent.items():
        assert len(read['/' + topic]) == len(messages), topic
        for k, (expected, actual) in enumerate(zip(messages, read['/' + topic])):
            assert_same(expected, actual, f'{topic}[{k}]')


K_NUMBERED = 200          # numbered messages before the signal wait (1 s at 200 Hz)
PERIOD = 0.005            # s, ~200 Hz


class Chatter:
    """Publishes Int64 messages at ~200 Hz, remembering when each went out."""

    def __init__(self, context):
        self.node = rclpy.create_node('chatter_source', context=context)
        self.pub = self.node.create_publisher(Int64, 'chatter_topic', LOOP_QOS)
        self.sent: list[tuple[int, float]] = []
        self._next = time.monotonic()

    def publish(self, number):
        delay = self._next - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        self.pub.publish(Int64(data=number))
        self.sent.append((number, time.monotonic()))
        self._next = max(self._next + PERIOD, time.monotonic() - PERIOD)

    def publish_for(self, seconds, first, step=1):
        """Publish ``first``, ``first + step``, ... for ``seconds``; return the next number."""
        number, end = first, time.monotonic() + seconds
        while time.monotonic() < end:
            self.publish(number)
            number += step
        return number


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_record_cli_closes_a_complete_bag_on_signal(tmp_path, ros_context, domain_id, signum):
    bag = tmp_path / 'chatter_bag'
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    chatter = Chatter(ros_context)
    proc = subprocess.Popen(
        [sys.executable, '-m', 'brachiation_experiments.recorder', 'chatter_topic',
         '--out', str(bag)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # Warm-up (-1) until the recorder has discovered the topic and subscribed, then 0.3 s
        # more so that its side of the match is complete before message 0.
        deadline = time.monotonic() + 10.0
        while chatter.pub.get_subscription_count() == 0:
            assert proc.poll() is None, f'recorder exited early: {proc.communicate()}'
            assert time.monotonic() < deadline, 'recorder never subscribed'
            chatter.publish(-1)
        chatter.publish_for(0.3, -1, step=0)
        chatter.sent = [s for s in chatter.sent if s[0] >= 0]
        for number in range(K_NUMBERED):
            chatter.publish(number)
        number = chatter.publish_for(1.0, K_NUMBERED)
        signal_time = time.monotonic()
        proc.send_signal(signum)
        last_before_signal = number - 1
        chatter.publish_for(0.3, number)  # the publisher keeps going while the recorder stops
        out, err = proc.communicate(timeout=10.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        chatter.node.destroy_node()
    assert proc.returncode == 0, f'exit {proc.returncode}\nstdout: {out}\nstderr: {err}'
    assert f'closed {bag}' in out, out

    numbers = [msg.data for topic, _, msg in read_messages(bag) if msg.data >= 0]
    gaps = [i for i, n in enumerate(numbers) if n != i]
    assert not gaps, f'not a contiguous prefix of 0, 1, ...: first mismatch at index {gaps[:1]}'
    old_enough = [n for n, sent_at in chatter.sent if sent_at <= signal_time - 0.5]
    assert old_enough and old_enough[-1] >= K_NUMBERED - 1
    assert len(numbers) >= old_enough[-1] + 1, \
        f'recorded 0..{len(numbers) - 1}, but {old_enough[-1]} was sent 0.5 s before the signal'
    assert len(numbers) - 1 <= chatter.sent[-1][0]
    # Nothing sent before the signal is lost (the loop takes every message as it arrives).
    assert len(numbers) - 1 >= last_before_signal - 20, (len(numbers), last_before_signal)


def test_recorder_adapts_qos_to_latched_and_best_effort_publishers(tmp_path, ros_context,
                                                                   executor):
    """A setpoint schedule latched before the recorder started, and a best-effort topic."""
    from brachiation_common.qos import SETPOINT_QOS
    from rclpy.qos import qos_profile_sensor_data

    peer = rclpy.create_node('recorder_test_peer', context=ros_context)
    executor.add_node(peer)
    latched = peer.create_publisher(JointState, topics.SETPOINT, SETPOINT_QOS)
    schedule = [joint_state(k) for k in range(3)]
    for msg in schedule:  # published before any subscriber exists
        latched.publish(msg)
    best_effort = peer.create_publisher(Int64, 'sensor', qos_profile_sensor_data)
    recorder = BagRecorder(tmp_path / 'bag', [topics.SETPOINT, 'sensor'], context=ros_context)
    executor.add_node(recorder)
    try:
        assert spin_until(executor, lambda: not recorder.discover()), 'topics not discovered'
        assert spin_until(executor, lambda: recorder.counts['/setpoint'] == len(schedule)), \
            f'latched setpoints not recorded: {recorder.counts}'
        assert spin_until(executor, lambda: best_effort.get_subscription_count() > 0)
        for number in range(5):
            best_effort.publish(Int64(data=number))
            assert spin_until(executor, lambda: recorder.counts['/sensor'] > number, 5.0)
    finally:
        recorder.close()
    read = list(read_messages(tmp_path / 'bag', [topics.SETPOINT]))
    for k, (expected, (_, _, actual)) in enumerate(zip(schedule, read)):
        assert_same(expected, actual, f'setpoint[{k}]')
    assert len(read) == len(schedule)
    assert [m.data for _, _, m in read_messages(tmp_path / 'bag', ['/sensor'])] == list(range(5))


def test_recorder_buffers_a_burst_while_not_spinning(tmp_path, ros_context, executor):
    """Its deep history keeps messages that arrive while the writer is busy (not spinning)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    peer = rclpy.create_node('recorder_test_peer', context=ros_context)
    executor.add_node(peer)
    pub = peer.create_publisher(Int64, 'burst',
                                QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE))
    recorder = BagRecorder(tmp_path / 'bag', {'burst': 'std_msgs/msg/Int64'}, context=ros_context)
    executor.add_node(recorder)
    try:
        assert spin_until(executor, lambda: pub.get_subscription_count() > 0 and all(
            s.get_publisher_count() > 0 for s in recorder.subscriptions))
        for number in range(300):  # 30 times the control loop's depth of 10
            pub.publish(Int64(data=number))
        time.sleep(0.2)
        assert spin_until(executor, lambda: recorder.counts['/burst'] == 300, 10.0), \
            recorder.counts
    finally:
        recorder.close()
    assert [m.data for _, _, m in read_messages(tmp_path / 'bag')] == list(range(300))


def test_listener_sees_the_recorded_bytes_and_the_runner_reads_their_stamp(tmp_path, ros_context,
                                                                           executor):
    """``add_listener`` gets every recorded message's raw bytes; ``header_stamp_seconds`` reads
    the header stamp from them (how the runner's clock follows the ground truth)."""
    from brachiation_experiments.graph import header_stamp_seconds

    recorder = BagRecorder(tmp_path / 'bag', {'/joint_states': 'sensor_msgs/msg/JointState'},
                           context=ros_context)
    heard = []
    recorder.add_listener(topics.JOINT_STATES, heard.append)
    executor.add_node(recorder)
    node = rclpy.create_node('stamp_source', context=ros_context)
    executor.add_node(node)
    publisher = node.create_publisher(JointState, topics.JOINT_STATES, LOOP_QOS)
    assert spin_until(executor, lambda: publisher.get_subscription_count() >= 1, timeout=10.0), \
        'the recorder did not subscribe'
    stamps = [(0, 0), (12, 345_000_000), (2_000_000_000, 999_999_999)]
    for sec, nanosec in stamps:
        msg = JointState(name=['joint1'], position=[0.5])
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id = 'a frame id of some length'
        publisher.publish(msg)
    assert spin_until(executor, lambda: len(heard) == len(stamps), timeout=10.0), \
        f'listener heard {len(heard)} of {len(stamps)} messages'
    recorder.close()
    assert [header_stamp_seconds(raw) for raw in heard] == \
        [pytest.approx(sec + nanosec * 1e-9, abs=1e-9) for sec, nanosec in stamps]
    from rosbags.rosbag2 import Reader

    with Reader(tmp_path / 'bag') as reader:
        assert [bytes(raw) for _, _, raw in reader.messages()] == heard, 'the bytes written'
    executor.remove_node(node)
    node.destroy_node()


def test_the_start_up_wait_counts_loop_nodes_not_the_runners_own_subscriptions(tmp_path,
                                                                                ros_context,
                                                                                executor):
    """The runner's recorder and live-metrics collector subscribe to state_estimate themselves:
    a count of subscriptions is met by them with no controller there; the wait asks for the
    controller node by name."""
    from brachiation_experiments.graph import (REQUIRED_SUBSCRIBERS, TOPIC_TYPES, collector_node,
                                               missing_readers)
    from brachiation_msgs.msg import StateEstimate

    recorder = BagRecorder(tmp_path / 'bag', TOPIC_TYPES, context=ros_context)
    executor.add_node(recorder)
    executor.add_node(collector_node(ros_context))

    def readers_of(topic):
        return {info.node_name for info in recorder.get_subscriptions_info_by_topic(
            recorder.resolve_topic_name(topic))}
    estimate = topics.STATE_ESTIMATE
    try:
        assert spin_until(executor, lambda: recorder.count_subscribers(estimate)
                          >= REQUIRED_SUBSCRIBERS[estimate]), 'collector not discovered'
        assert missing_readers(readers_of)[estimate] == ('controller_node',), \
            'the recorder and the collector must not stand in for the controller'
        controller = rclpy.create_node('controller_node', context=ros_context)
        controller.create_subscription(StateEstimate, estimate, lambda _: None, LOOP_QOS)
        executor.add_node(controller)
        assert spin_until(executor, lambda: estimate not in missing_readers(readers_of)), \
            'the controller node subscribed but is still missing'
        assert topics.JOINT_STATES in missing_readers(readers_of), 'no estimator yet'
    finally:
        recorder.close()
