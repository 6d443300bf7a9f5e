"""The loop's messages read and written as bytes (brachiation_common.cdr / loop_messages) agree
with rclpy's own serialization, both ways, on drawn messages; garbage is refused, never raised
as anything but CdrFormatError."""
import math
import random

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from brachiation_common.cdr import CdrFormatError, Header, MultiArrayLayout, Stamp
from brachiation_common.loop_messages import (ControllerStatusView,
                                              JointStateView, StateEstimateView, message_bytes,
                                              read_controller_status, read_float64_array,
                                              read_joint_state, read_state_estimate)
from brachiation_msgs.msg import StateEstimate

DRAWS = 300
TEXTS = ('', 'a', 'ab', 'abc', 'abcd', 'joint1', 'gripper_A', 'Größe ✓', 'x' * 37)


def _floats(rng: random.Random, n: int) -> list:
    pool = (0.0, -0.0, 1.0, -1e308, 1e308, math.inf, -math.inf, 5e-324, math.pi)
    return [rng.choice(pool) if rng.random() < 0.3 else rng.uniform(-1e3, 1e3)
            for _ in range(n)]


def _same(a, b) -> bool:
    """Equal values, NaN equal to NaN, -0.0 told from 0.0 (the bytes must carry the sign)."""
    return len(a) == len(b) and all(
        (math.isnan(x) and math.isnan(y)) or (x == y and math.copysign(1, x) == math.copysign(1, y))
        for x, y in zip(a, b))


def _joint_state(rng: random.Random) -> JointState:
    msg = JointState()
    msg.header.stamp.sec = rng.randint(-2**31, 2**31 - 1)
    msg.header.stamp.nanosec = rng.randint(0, 2**32 - 1)
    msg.header.frame_id = rng.choice(TEXTS)
    msg.name = [rng.choice(TEXTS) for _ in range(rng.randint(0, 5))]
    msg.position, msg.velocity, msg.effort = (_floats(rng, rng.randint(0, 6)) for _ in range(3))
    if rng.random() < 0.2:
        msg.position = [math.nan] + list(msg.position)
    return msg


def _header(msg) -> Header:
    return Header(Stamp(msg.header.stamp.sec, msg.header.stamp.nanosec), msg.header.frame_id)


def _check_joint_state(view, msg) -> None:
    assert (view.header.stamp.sec, view.header.stamp.nanosec) == (msg.header.stamp.sec,
                                                                  msg.header.stamp.nanosec)
    assert view.header.frame_id == msg.header.frame_id
    assert list(view.name) == list(msg.name)
    for field in ('position', 'velocity', 'effort'):
        assert _same(getattr(view, field), list(getattr(msg, field))), field


def test_joint_states_read_and_written_as_rclpy_serializes_them():
    rng = random.Random(1)
    for _ in range(DRAWS):
        msg = _joint_state(rng)
        _check_joint_state(read_joint_state(serialize_message(msg)), msg)
        data = message_bytes(JointStateView(
            _header(msg), msg.name, msg.position, msg.velocity, msg.effort))
        _check_joint_state(read_joint_state(data), deserialize_message(data, JointState))
        _check_joint_state(read_joint_state(data), msg)


def test_state_estimates_read_and_written_as_rclpy_serializes_them():
    rng = random.Random(2)
    for _ in range(DRAWS):
        base = _joint_state(rng)
        msg = StateEstimate(header=base.header, name=base.name, position=base.position,
                            velocity=base.velocity, covariance=_floats(rng, rng.choice((0, 36))),
                            innovation=_floats(rng, rng.randint(0, 3)),
                            health=rng.randint(0, 255), healthy=rng.random() < 0.5,
                            theta=_floats(rng, 1)[0], step=rng.randint(0, 2**64 - 1),
                            message=rng.choice(TEXTS))
        data = message_bytes(StateEstimateView(
            _header(msg), msg.name, msg.position, msg.velocity, msg.covariance, msg.innovation,
            msg.health, msg.healthy, msg.theta, msg.step, msg.message))
        for view, reference in ((read_state_estimate(serialize_message(msg)), msg),
                                (read_state_estimate(data), deserialize_message(data,
                                                                                StateEstimate))):
            assert view.header.frame_id == reference.header.frame_id
            assert view.header.stamp.sec == reference.header.stamp.sec
            assert list(view.name) == list(reference.name)
            for field in ('position', 'velocity', 'covariance', 'innovation'):
                assert _same(getattr(view, field), list(getattr(reference, field))), field
            assert (view.health, view.healthy, view.step, view.message) == (
                reference.health, reference.healthy, reference.step, reference.message)
            assert _same([view.theta], [reference.theta])


def test_effort_commands_read_and_written_as_rclpy_serializes_them():
    rng = random.Random(3)
    for _ in range(DRAWS):
        msg = Float64MultiArray(data=_floats(rng, rng.randint(0, 7)))
        for _ in range(rng.randint(0, 2)):   # a layout that a command need not carry
            msg.layout.dim.append(MultiArrayDimension(label=rng.choice(TEXTS),
                                                      size=rng.randint(0, 9), stride=3))
        msg.layout.data_offset = rng.randint(0, 5)
        view = read_float64_array(serialize_message(msg))
        assert _same(view.data, list(msg.data))
        assert view.layout == MultiArrayLayout(
            tuple((d.label, d.size, d.stride) for d in msg.layout.dim), msg.layout.data_offset)
        back = deserialize_message(message_bytes(view), Float64MultiArray)
        assert _same(back.data, list(msg.data)) and back.layout == msg.layout


@pytest.mark.parametrize('read', [read_joint_state, read_state_estimate, read_float64_array,
                                  read_controller_status])
def test_garbage_and_truncated_bytes_are_refused_as_a_format_error(read):
    """Every prefix of a valid message and random bytes: a view or CdrFormatError, nothing
    else (an IndexError, struct.error or MemoryError would kill a node's callback)."""
    rng = random.Random(4)
    valid = serialize_message(StateEstimate(name=['joint1', 'joint2', 'joint3'],
                                            position=[1.0, 2.0, 3.0], covariance=[0.5] * 36,
                                            message='ok'))
    candidates = [valid[:k] for k in range(len(valid))]
    candidates += [bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 64)))
                   for _ in range(500)]
    candidates += [b'\x00\x01\x00\x00' + bytes([255] * 12),   # a count of 2**32 - 1
                   b'\x00\x00\x00\x00' + bytes(range(40))]    # big-endian
    refused = 0
    for data in candidates:
        try:
            read(data)
        except CdrFormatError:
            refused += 1
    assert refused >= len(valid) - 8   # the prefixes cut inside a field are all refused


def test_controller_statuses_read_and_written_as_rclpy_serializes_them():
    from brachiation_msgs.msg import ControllerStatus
    rng = random.Random(5)
    for _ in range(DRAWS):
        n = rng.randint(0, 3)
        view = ControllerStatusView(
            Header(Stamp(rng.randint(0, 2**31 - 1), rng.randint(0, 10**9 - 1)),
                   rng.choice(TEXTS)), rng.randint(0, 255), rng.choice(TEXTS),
            rng.randint(0, 2**64 - 1), rng.randint(0, 2**32 - 1), rng.random() < 0.5,
            rng.random() < 0.5, rng.randint(0, 2**32 - 1), *_floats(rng, 2),
            rng.randint(0, 2**32 - 1), *_floats(rng, 2), _floats(rng, 2 * 3 * (n > 0)), 2, 6,
            _floats(rng, 1)[0], _floats(rng, 3 * n), _floats(rng, n), _floats(rng, n),
            [rng.random() < 0.5 for _ in range(n)], rng.choice(TEXTS))
        data = message_bytes(view)
        typed = deserialize_message(data, ControllerStatus)
        for back in (read_controller_status(data), read_controller_status(serialize_message(typed))):
            for field in ControllerStatusView._fields:
                mine, theirs = getattr(view, field), getattr(back, field)
                if field == 'header':
                    assert (tuple(mine.stamp), mine.frame_id) == (tuple(theirs.stamp),
                                                                  theirs.frame_id)
                elif isinstance(mine, float):
                    assert _same([mine], [theirs]), field
                elif isinstance(mine, (list, tuple)) and mine and isinstance(mine[0], float):
                    assert _same(theirs, mine), field
                else:
                    assert list(theirs) == list(mine) if isinstance(mine, (list, tuple)) \
                        else theirs == mine, field
        assert typed.tick == view.tick and typed.message == view.message


def test_a_repeated_shape_is_read_and_written_by_its_compiled_layout_exactly():
    """The loop's case: the same names and lengths every tick. After the first message the
    compiled layout reads and writes them (cdr_layouts); every message still equals rclpy's, and
    a message of the learnt length whose counts or terminators differ is not read by it."""
    from brachiation_common import cdr_layouts
    from brachiation_common.loop_messages import SCHEMAS
    rng = random.Random(6)
    kinds = SCHEMAS[StateEstimateView]
    for k in range(200):
        msg = StateEstimate(name=['joint1', 'joint2', 'joint3'], position=_floats(rng, 3),
                            velocity=_floats(rng, 3), covariance=_floats(rng, 36),
                            innovation=_floats(rng, 3), health=k % 5, healthy=k % 2 == 0,
                            theta=rng.uniform(0, 9), step=k, message='ab' if k % 3 else 'cd')
        msg.header.stamp.sec, msg.header.frame_id = k, 'gripper_a'
        data = serialize_message(msg)
        if k:   # learnt from the first: the compiled path reads it
            assert cdr_layouts.unpack(kinds, data) is not None
        view = read_state_estimate(data)
        assert _same(view.covariance, list(msg.covariance)) and view.step == k
        assert view.message == msg.message and view.healthy == msg.healthy
        written = message_bytes(view)
        assert cdr_layouts.pack(kinds, view) == written
        again = deserialize_message(written, StateEstimate)
        assert _same(again.position, list(msg.position)) and again.theta == msg.theta
    # the learnt length, but the position count says 2 (its bytes shifted): not the fast path
    base = bytearray(data)
    count_at = base.index(b'\x03\x00\x00\x00', 4 + 8 + 4 + 10 + 4)
    base[count_at] = 2
    assert cdr_layouts.unpack(kinds, bytes(base)) is None
    try:
        read_state_estimate(bytes(base))
    except CdrFormatError:
        pass
    # the learnt length, a string without its terminator: not the fast path either
    unterminated = bytearray(data)
    unterminated[-1] = ord('x')
    assert cdr_layouts.unpack(kinds, bytes(unterminated)) is None
    with pytest.raises(CdrFormatError):
        read_state_estimate(bytes(unterminated))


def test_the_compiled_format_caches_do_not_grow_with_ever_new_lengths():
    """A writer of ever-new sequence lengths (a fuzzer, a hostile node) leaves bounded caches."""
    from brachiation_common import cdr, cdr_layouts
    for n in range(2000):
        data = serialize_message(JointState(name=['j'] * (n % 7), position=[0.5] * n))
        assert len(read_joint_state(data).position) == n
    assert len(cdr._STRUCTS) <= 257 and len(cdr_layouts._COMPILED) <= 257
