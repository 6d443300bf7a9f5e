"""controller_node over real DDS: tracking a reference_trajectory, its checks at the edge, and the
"latest of setpoint and reference wins" rule."""
import math

import numpy as np
import pytest
from trajectory_msgs.msg import JointTrajectory

from brachiation_common import topics
from brachiation_common.conversions import seconds_to_stamp, stamp_to_seconds, trajectory_msg
from brachiation_common.qos import LATCHED_QOS
from brachiation_control.controller_factory import make_controller
from brachiation_control.reference import reference_from_points
from brachiation_msgs.msg import ControllerStatus
from conftest import spin_until
from test_node_controller import JOINTS, _lockstep, publish_estimate, publish_setpoint

HANGING = (math.pi / 2, 0.0, 0.0)


def _swing_points(n=21, duration=2.0):
    """A smooth motion from hanging at rest (positions, velocities, accelerations per point)."""
    t = np.linspace(0.0, duration, n)
    w = 2.0 * math.pi / duration
    amplitude = np.array((0.3, 0.5, -0.2))
    s = (1.0 - np.cos(w * t))[:, None] / 2.0
    positions = np.array(HANGING) + amplitude * s
    velocities = amplitude * (w * np.sin(w * t))[:, None] / 2.0
    accelerations = amplitude * (w * w * np.cos(w * t))[:, None] / 2.0
    return t, positions, velocities, accelerations


def _publisher(peer):
    return peer.node.create_publisher(JointTrajectory, topics.REFERENCE_TRAJECTORY, LATCHED_QOS)


def _states(positions, velocities):
    x = np.empty((len(positions), 6))
    x[:, 0::2], x[:, 1::2] = positions, velocities
    return x


def test_reference_is_tracked_exactly_as_the_core_does(executor, ros_context):
    node, peer = _lockstep(executor, ros_context)
    publisher = _publisher(peer)
    assert spin_until(executor, lambda: publisher.get_subscription_count() > 0)
    start = 1.0
    t, q, w, a = _swing_points()
    publisher.publish(trajectory_msg(JOINTS, start, t, q, w, a))
    executor.spin_once(timeout_sec=0.1)
    # the same reference and ticks in the core
    core = make_controller(node.config)
    t_wire = [stamp_to_seconds(seconds_to_stamp(v)) for v in t]   # as a Duration carries it
    core.set_reference(reference_from_points(0.0, t_wire, q, w, a).shifted(start))
    x_ref = _states(q, w)
    rng = np.random.default_rng(5)
    for k, tick_time in enumerate((1.0, 1.25, 1.5, 2.0, 2.9, 3.5)):
        x_hat = x_ref[min(int(round((tick_time - start) / 0.1)), len(t) - 1)] + rng.normal(
            0, 0.01, 6)
        count = len(peer.statuses)
        publish_estimate(peer, tick_time, x_hat[0::2], x_hat[1::2])
        assert spin_until(executor, lambda: len(peer.statuses) > count), f'no tick {k}'
        status = peer.statuses[-1]
        assert status.mode == ControllerStatus.MODE_ACTIVE, status.message
        expected = core.compute(x_hat, stamp_to_seconds(seconds_to_stamp(tick_time)))
        np.testing.assert_array_equal(status.effort, expected.u)
        np.testing.assert_array_equal(status.tracking_error, expected.e)
    # the last ticks are after the end: the reference is held at its last point
    np.testing.assert_allclose(core.setpoint, x_ref[-1], atol=1e-12)
    assert node.rejected_messages == 0


@pytest.mark.parametrize('change, reason', [
    (lambda m: setattr(m.points[3].time_from_start, 'nanosec', 0), 'increasing'),
    (lambda m: m.points[2].positions.__setitem__(0, float('nan')), 'non-finite'),
    (lambda m: setattr(m, 'joint_names', ['joint1', 'joint2', 'elbow']), 'unknown'),
    (lambda m: [p.effort.__setitem__(2, 1.0) for p in m.points], 'passive'),
    (lambda m: [p.effort.__setitem__(0, 1e4) for p in m.points], 'limit'),
    (lambda m: m.points[4].velocities.__setitem__(1, 1e5), 'rate'),
    (lambda m: setattr(m.points[1], 'velocities', []), 'velocities'),
])
def test_bad_references_are_rejected_and_change_nothing(executor, ros_context, change, reason,
                                                        caplog):
    node, peer = _lockstep(executor, ros_context)
    publisher = _publisher(peer)
    assert spin_until(executor, lambda: publisher.get_subscription_count() > 0)
    t, q, w, a = _swing_points()
    msg = trajectory_msg(JOINTS, 0.0, t, q, w, a, efforts=np.zeros((len(t), 3)))
    change(msg)
    publisher.publish(msg)
    assert spin_until(executor, lambda: node.rejected_messages == 1), reason
    assert node.controller.reference is None and node.controller.setpoint is None


def test_latest_of_setpoint_and_reference_wins(executor, ros_context):
    node, peer = _lockstep(executor, ros_context)
    publisher = _publisher(peer)
    assert spin_until(executor, lambda: publisher.get_subscription_count() > 0)
    setpoint = (math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5)
    publish_setpoint(peer, setpoint)
    assert spin_until(executor, lambda: len(node.loop.setpoints) == 1)   # queued, due at once
    publish_estimate(peer, 0.5, HANGING)
    assert spin_until(executor, lambda: peer.statuses), 'no tick'
    np.testing.assert_allclose(peer.statuses[-1].tracking_error[0::2],
                               np.subtract(HANGING, setpoint), atol=1e-12)
    # a future setpoint queued, then a reference stamped 0 (= from the latest estimate): the
    # reference wins and drops the queued setpoint
    publish_setpoint(peer, HANGING, t=0.8)
    assert spin_until(executor, lambda: len(node.loop.setpoints) == 1)
    t, q, w, a = _swing_points()
    publisher.publish(trajectory_msg(JOINTS, 0.0, t, q, w, a))
    assert spin_until(executor, lambda: node.controller.reference is not None)
    assert node.controller.reference.start_time == 0.5 and len(node.loop.setpoints) == 0
    for tick_time in (0.9, 1.5):
        count = len(peer.statuses)
        publish_estimate(peer, tick_time, HANGING)
        assert spin_until(executor, lambda: len(peer.statuses) > count)
    x_d, _ = node.controller.reference.sample(1.5)
    np.testing.assert_allclose(peer.statuses[-1].tracking_error,
                               np.array((HANGING[0], 0, HANGING[1], 0, HANGING[2], 0)) - x_d,
                               atol=1e-12)
    # a setpoint after the reference ends it
    publish_setpoint(peer, setpoint)
    assert spin_until(executor, lambda: len(node.loop.setpoints) == 1)
    count = len(peer.statuses)
    publish_estimate(peer, 1.6, HANGING)
    assert spin_until(executor, lambda: len(peer.statuses) > count)
    assert node.controller.reference is None
    np.testing.assert_allclose(peer.statuses[-1].tracking_error[0::2],
                               np.subtract(HANGING, setpoint), atol=1e-12)
    # an empty trajectory stops tracking: back to the last setpoint
    publisher.publish(trajectory_msg(JOINTS, 0.0, t, q, w, a))
    assert spin_until(executor, lambda: node.controller.reference is not None)
    publisher.publish(JointTrajectory(joint_names=JOINTS))
    assert spin_until(executor, lambda: node.controller.reference is None)
    np.testing.assert_allclose(node.controller.setpoint[0::2], setpoint)
    assert node.rejected_messages == 0


def test_a_large_reference_is_read_over_ticks_and_no_tick_waits(executor, ros_context):
    """Issue 22: a valid 10 000-point reference is read REFERENCE_POINTS_PER_TICK points per
    tick: every estimate is answered by its tick while it is read, and it takes effect on the
    tick the count says (lockstep: ticks counted, no wall time); one point more than
    MAX_REFERENCE_POINTS is refused unread, with the reason."""
    from brachiation_control.reference import MAX_REFERENCE_POINTS, REFERENCE_POINTS_PER_TICK

    node, peer = _lockstep(executor, ros_context)
    publisher = _publisher(peer)
    assert spin_until(executor, lambda: publisher.get_subscription_count() > 0)
    publish_setpoint(peer, HANGING)
    n = MAX_REFERENCE_POINTS
    t = np.arange(n) * 1e-3
    q = np.tile(np.add(HANGING, (0.1, 0.2, -0.1)), (n, 1))
    publisher.publish(trajectory_msg(JOINTS, 0.0, t, q, np.zeros((n, 3))))
    assert spin_until(executor, lambda: node._pending_reference is not None, timeout=60.0)
    assert node._pending_reference.read == REFERENCE_POINTS_PER_TICK   # one budget on receipt
    ticks_to_read = -(-n // REFERENCE_POINTS_PER_TICK) - 1
    for k in range(ticks_to_read + 1):
        count = len(peer.statuses)
        publish_estimate(peer, 0.01 * (k + 1), HANGING)
        assert spin_until(executor, lambda: len(peer.statuses) > count), f'tick {k} waited'
        if k < ticks_to_read - 1:
            assert node.controller.reference is None, f'applied early, tick {k}'
    assert node._pending_reference is None and node.controller.reference is not None
    assert node.rejected_messages == 0
    # one point over: refused without reading a point (size alone, or the count in the header)
    publisher.publish(trajectory_msg(JOINTS, 0.0, np.arange(n + 1) * 1e-3,
                                     np.tile(HANGING, (n + 1, 1)), np.zeros((n + 1, 3))))
    assert spin_until(executor, lambda: node.rejected_messages == 1, timeout=60.0)
    assert node._pending_reference is None
    assert node.reference_bytes_max < 2 * n * 120   # the size bound is of the order of the count's


def test_the_bytes_reader_equals_rclpy_and_refuses_what_it_cannot_read():
    """trajectory_cdr reads what rclpy's deserializer reads, field for field, whatever the
    fields present (the layout repeats per point or per pair), in any steps; truncated bytes,
    a count beyond the limit or beyond the bytes are refused (no numpy over garbage)."""
    from rclpy.serialization import serialize_message

    from brachiation_common.trajectory_cdr import TrajectoryDecoder, TrajectoryFormatError

    rng = np.random.default_rng(3)
    wanted = ['joint1', 'joint2', 'joint3']
    for extras in ((None, None), ('a', None), (None, 'e'), ('a', 'e')):
        n = 2501
        t = np.cumsum(rng.uniform(1e-4, 1e-2, n))
        q, w, a, e = (rng.normal(size=(n, 3)) for _ in range(4))
        msg = trajectory_msg(['joint2', 'joint3', 'joint1'], 12.25, t, q, w,
                             a if extras[0] else None, e if extras[1] else None)
        msg.header.frame_id = 'gripper_b'
        data = serialize_message(msg)
        for budget in (1, 7, 1000, n):
            decoder = TrajectoryDecoder(data, n)
            steps = 0
            while not decoder.advance(budget):
                steps += 1
            assert steps == -(-n // budget) - 1
            points = decoder.points(wanted)
            order = [2, 0, 1]
            assert decoder.frame_id == 'gripper_b' and points.start == 12.25
            np.testing.assert_array_equal(points.times, [p.time_from_start.sec + p.time_from_start
                                                         .nanosec * 1e-9 for p in msg.points])
            np.testing.assert_array_equal(points.positions, q[:, order])
            np.testing.assert_array_equal(points.velocities, w[:, order])
            assert (points.accelerations is None) == (extras[0] is None)
            assert (points.efforts is None) == (extras[1] is None)
            if extras[1]:
                np.testing.assert_array_equal(points.efforts, e[:, order])
    with pytest.raises(TrajectoryFormatError, match='at most 2500'):
        TrajectoryDecoder(data, 2500)
    with pytest.raises(TrajectoryFormatError, match='truncated'):
        decoder = TrajectoryDecoder(data[:len(data) // 2], n)
        decoder.points(wanted)
    forged = bytearray(serialize_message(trajectory_msg(wanted, 0.0, [0.0], [HANGING], [HANGING])))
    count_at = forged.find((1).to_bytes(4, 'little'), 48)   # the points count after the names
    forged[count_at:count_at + 4] = (10**6).to_bytes(4, 'little')
    with pytest.raises(TrajectoryFormatError, match='cannot fit'):
        TrajectoryDecoder(bytes(forged), 10**7)
    # a point of another length in the middle: read point by point, and refused by its length
    t, q, w, _ = _swing_points()
    msg = trajectory_msg(wanted, 0.0, t, q, w)
    msg.points[10].velocities = [0.0, 0.0]
    with pytest.raises(TrajectoryFormatError, match='velocities has 2 values'):
        TrajectoryDecoder(serialize_message(msg), 100).points(wanted)
