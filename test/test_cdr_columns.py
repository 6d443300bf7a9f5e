"""The columnar CDR decoder (brachiation_experiments.cdr_columns) against rosbags' own
deserializer, message by message, on layouts that differ in every way the grouping must see."""
from __future__ import annotations

import numpy as np
import pytest

from brachiation_experiments.bagio import typestore
from brachiation_experiments.cdr_columns import decode_columns

STORE = typestore()
JOINT_STATE = 'sensor_msgs/msg/JointState'
STATE_ESTIMATE = 'brachiation_msgs/msg/StateEstimate'
STATUS = 'brachiation_msgs/msg/ControllerStatus'


def _header(rng, frame_id='world'):
    Header = STORE.types['std_msgs/msg/Header']
    Time = STORE.types['builtin_interfaces/msg/Time']
    return Header(stamp=Time(sec=int(rng.integers(0, 2**31)), nanosec=int(rng.integers(0, 10**9))),
                  frame_id=frame_id)


def _joint_state(rng, names, counts, frame_id='world'):
    return STORE.types[JOINT_STATE](
        header=_header(rng, frame_id), name=list(names),
        position=rng.normal(size=counts[0]), velocity=rng.normal(size=counts[1]),
        effort=rng.normal(size=counts[2]))


def _value(message, path):
    for part in path.split('.'):
        message = getattr(message, part)
    return message


def _assert_decoded_as_rosbags(raws, typename):
    groups = decode_columns(raws, typename, STORE)
    seen = np.concatenate([g.indices for g in groups])
    assert sorted(seen.tolist()) == list(range(len(raws))), 'every message exactly once'
    for group in groups:
        for row, index in enumerate(group.indices):
            reference = STORE.deserialize_cdr(raws[index], typename)
            for path, column in group.numbers.items():
                np.testing.assert_array_equal(column[row], np.asarray(_value(reference, path)),
                                              err_msg=f'{path} of message {index}')
            for path, text in group.strings.items():
                assert _value(reference, path) == text, path
    return groups


def test_joint_states_of_several_layouts_decode_as_rosbags_does():
    rng = np.random.default_rng(7)
    layouts = [(('joint1', 'joint2', 'joint3'), (3, 3, 3), 'world'),
               (('joint1', 'joint2', 'joint3'), (3, 3, 0), 'world'),      # no effort
               (('joint3', 'joint1', 'joint2'), (3, 3, 3), 'world'),      # other order, same size
               (('jointA', 'joint2', 'joint3'), (3, 3, 3), 'world'),      # same length, other name
               ((), (0, 0, 0), ''),                                      # empty
               (('joint1', 'joint2', 'joint3'), (3, 3, 3), 'worlds'),     # shifted by one byte
               (('j1', 'j2', 'j3', 'j4', 'j5'), (5, 5, 5), 'world')]
    choice = rng.integers(0, len(layouts), size=300)
    messages = [_joint_state(rng, *layouts[k]) for k in choice]
    raws = [bytes(STORE.serialize_cdr(m, JOINT_STATE)) for m in messages]
    groups = _assert_decoded_as_rosbags(raws, JOINT_STATE)
    assert len(groups) == len(set(choice.tolist()))


def test_big_endian_messages_decode_in_native_order():
    rng = np.random.default_rng(8)
    messages = [_joint_state(rng, ('joint1', 'joint2', 'joint3'), (3, 3, 3)) for _ in range(20)]
    raws = [bytes(STORE.serialize_cdr(m, JOINT_STATE, little_endian=False)) for m in messages]
    assert raws[0][1] == 0, 'big-endian encapsulation'
    groups = _assert_decoded_as_rosbags(raws, JOINT_STATE)
    assert groups[0].numbers['position'].dtype.isnative


def test_our_messages_with_scalars_bools_and_strings_decode_as_rosbags_does():
    rng = np.random.default_rng(9)
    Status = STORE.types[STATUS]
    statuses = []
    for k in range(60):
        statuses.append(Status(
            header=_header(rng), mode=int(rng.integers(0, 6)), controller_type='hinf',
            tick=k, rejected_inputs=int(rng.integers(0, 5)), riccati_ok=bool(k % 3),
            gain_reused=bool(k % 2), riccati_failures=k // 7,
            riccati_residual=float(rng.normal()), solve_time_us=float(rng.uniform(50, 500)),
            solver_iterations=int(rng.integers(0, 4)), p_min_eigenvalue=float(rng.uniform()),
            rho=30.0, gain=rng.normal(size=12), gain_rows=2, gain_cols=6,
            lyapunov_value=float(rng.uniform()), tracking_error=rng.normal(size=6),
            effort_unclipped=rng.normal(size=2), effort=rng.normal(size=2),
            saturated=np.array([k % 2 == 0, k % 5 == 0]),
            message='' if k % 4 else f'late by {k} ms'))
    groups = _assert_decoded_as_rosbags(
        [bytes(STORE.serialize_cdr(m, STATUS)) for m in statuses], STATUS)
    assert len(groups) > 2, 'the message text makes layouts'
    Estimate = STORE.types[STATE_ESTIMATE]
    estimates = [Estimate(header=_header(rng), name=['joint1', 'joint2', 'joint3'],
                          position=rng.normal(size=3), velocity=rng.normal(size=3),
                          covariance=rng.normal(size=36 if k % 2 else 0),
                          innovation=rng.normal(size=3), health=k % 5, healthy=k % 5 == 0,
                          theta=10.0, step=2**40 + k, message='')
                 for k in range(40)]
    _assert_decoded_as_rosbags([bytes(STORE.serialize_cdr(m, STATE_ESTIMATE)) for m in estimates],
                               STATE_ESTIMATE)


def test_a_truncated_message_is_refused():
    rng = np.random.default_rng(10)
    raw = bytes(STORE.serialize_cdr(_joint_state(rng, ('joint1',), (1, 1, 1)), JOINT_STATE))
    with pytest.raises(ValueError, match='fit'):
        decode_columns([raw[:-8]], JOINT_STATE, STORE)


def test_joint_values_by_name_from_bytes_and_from_objects_agree_and_short_messages_fail():
    from brachiation_experiments.bag_analysis import TopicColumns
    from brachiation_experiments.bagio import BagError
    from brachiation_common.topics import GROUND_TRUTH

    rng = np.random.default_rng(11)
    names = ('joint1', 'joint2', 'joint3')
    messages = [_joint_state(rng, order, (3, 3, 3))
                for order in [names, names[::-1], ('x', 'y', 'z'), names] * 5]
    raws = [bytes(STORE.serialize_cdr(m, JOINT_STATE)) for m in messages]
    from_bytes = TopicColumns(GROUND_TRUTH, len(raws), decode_columns(raws, JOINT_STATE, STORE))
    from_objects = TopicColumns.from_messages(GROUND_TRUTH, messages)
    for columns in (from_bytes, from_objects):
        values = columns.joint_values('position', names)
        for row, message in enumerate(messages):
            by_name = dict(zip(message.name, message.position))
            expected = ([by_name[n] for n in names] if set(names) <= set(by_name)
                        else list(message.position))        # unnamed: message order
            np.testing.assert_array_equal(values[row], expected)
        np.testing.assert_array_equal(
            columns.stamps_ns(), [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                                  for m in messages])
    short = [_joint_state(rng, ('joint1', 'joint2'), (2, 2, 2))]
    with pytest.raises(BagError, match='has 2 position values, expected 3'):
        TopicColumns.from_messages(GROUND_TRUTH, short).joint_values('position', names)
