"""A closed-loop run read back from a rosbag2 bag, as :class:`~.analysis.RunData` (no rclpy).

Works on bags written by ``brachiation-record`` and on bags recorded elsewhere (``ros2 bag
record``) with the same topics, in MCAP or sqlite3 storage.

Time base: every time is a header stamp (simulated time in a lockstep run), made relative to the
first (earliest) ``ground_truth/joint_states`` stamp; receive times in the bag are not used.

Topics read
-----------
``ground_truth/joint_states`` (sensor_msgs/JointState, required)
    t, x = [θ1, θ̇1, θ2, θ̇2, θ3, θ̇3], u = effort of joint1, joint2. Sorted by stamp; a stamp
    that occurs twice (the simulator's lockstep re-sends) counts once (the last received).
``setpoint`` (sensor_msgs/JointState, required)
    The stamp is the time the setpoint takes effect; a stamp of 0 or before the origin means
    "from the start" (t = 0). Identical re-sends count once; of several setpoints taking effect
    at the same time the one with the latest stamp (then the last received) wins, as in the
    controller.
``state_estimate`` (brachiation_msgs/StateEstimate, optional)
    Estimates stamped inside the ground truth's time span (the truth is interpolated there).
``controller_status`` (brachiation_msgs/ControllerStatus, optional)
    ``solve_time_us`` and ``riccati_ok`` of the ticks with ``mode == MODE_ACTIVE``.

Joint values are taken by name (``joint1``..``joint3``) when the message names them, else in
message order.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from rosbags.rosbag2 import Reader

from brachiation_common import topics
from brachiation_common.topics import CONTROLLER_STATUS, GROUND_TRUTH, SETPOINT, STATE_ESTIMATE
from brachiation_experiments.analysis import RunData
from brachiation_experiments.bagio import BagError, typestore
from brachiation_model import JOINT_NAMES, TORQUE_LIMITS, RobotParams
from brachiation_model.paper import Setpoint

#: Topics a run records (:mod:`brachiation_common.topics`; relative names resolve in the
#: recorder's namespace). Analysis needs :data:`REQUIRED_TOPICS`; the estimate and the status are
#: used when present; the rest are for inspection.
TOPICS = tuple(topics.recorded_types())
REQUIRED_TOPICS = (GROUND_TRUTH, SETPOINT)
MESSAGE_TYPES = {name: topics.by_name(name).type
                 for name in (GROUND_TRUTH, SETPOINT, STATE_ESTIMATE, CONTROLLER_STATUS)}
MODE_ACTIVE = 1  # brachiation_msgs/ControllerStatus.MODE_ACTIVE


def _stamp_ns(msg) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _by_name(msg, values: Sequence[float], field: str, topic: str, count: int = 3,
             joint_names: Sequence[str] = JOINT_NAMES) -> np.ndarray:
    """The ``count`` first values of ``field`` in ``joint_names`` order (by name when named)."""
    values = np.asarray(values, dtype=float)
    names = list(msg.name)
    if len(names) == len(values) and set(joint_names) <= set(names):
        values = values[[names.index(name) for name in joint_names]]
    if len(values) < count:
        raise BagError(f'{topic}: message stamped {_stamp_ns(msg)} ns has {len(values)} '
                       f'{field} values, expected {count}')
    return values[:count]


def _full_name(topic: str, namespace: str) -> str:
    if topic.startswith('/'):
        return topic
    return f"{namespace.rstrip('/')}/{topic}" if namespace else f'/{topic}'


def _read_topics(bag_path: Path, namespace: str) -> dict[str, list[object]]:
    """Messages of the analysed topics in receive order, keyed by the short topic name."""
    store = typestore()
    wanted = {_full_name(topic, namespace): topic for topic in MESSAGE_TYPES}
    try:
        reader = Reader(Path(bag_path))
        reader.open()
    except Exception as error:  # rosbags raises several types for unreadable bags
        raise BagError(f'cannot open bag {bag_path}: {error}') from error
    try:
        connections = []
        for connection in reader.connections:
            name = connection.topic if connection.topic.startswith('/') \
                else '/' + connection.topic
            topic = wanted.get(name)
            if topic is None:
                continue
            if connection.msgtype != MESSAGE_TYPES[topic]:
                raise BagError(f'{bag_path}: topic {connection.topic} has type '
                               f'{connection.msgtype}, expected {MESSAGE_TYPES[topic]}')
            connections.append((connection, topic))
        messages: dict[str, list[object]] = {topic: [] for topic in MESSAGE_TYPES}
        if connections:  # an empty list would mean "all connections" to rosbags
            topic_of = {c.id: t for c, t in connections}
            for connection, _, raw in reader.messages(connections=[c for c, _ in connections]):
                messages[topic_of[connection.id]].append(
                    store.deserialize_cdr(raw, connection.msgtype))
    except BagError:
        raise
    except Exception as error:
        raise BagError(f'cannot read bag {bag_path}: {error}') from error
    finally:
        reader.close()
    for topic in REQUIRED_TOPICS:
        if not messages[topic]:
            raise BagError(f'{bag_path}: no messages on required topic '
                           f'{_full_name(topic, namespace)}')
    return messages


def _unique_by_stamp(stamps: list[int]) -> np.ndarray:
    """Indices that sort ``stamps`` (stably), keeping the last received of equal stamps."""
    order = np.argsort(np.asarray(stamps, dtype=np.int64), kind='stable')
    sorted_stamps = np.asarray(stamps, dtype=np.int64)[order]
    keep = np.append(sorted_stamps[1:] != sorted_stamps[:-1], True)
    return order[keep]


def _ground_truth(msgs: list, params: RobotParams) -> tuple[int, np.ndarray, np.ndarray,
                                                            np.ndarray]:
    stamps = [_stamp_ns(m) for m in msgs]
    index = _unique_by_stamp(stamps)
    origin = stamps[index[0]]
    t = (np.asarray(stamps, dtype=np.int64)[index] - origin) * 1e-9
    names, joints = params.joint_names, params.state_dim // 2
    actuated = list(params.actuated_joints)
    x = np.empty((len(index), 2 * joints))
    u = np.empty((len(index), len(actuated)))
    for row, k in enumerate(index):
        msg = msgs[k]
        x[row, 0::2] = _by_name(msg, msg.position, 'position', GROUND_TRUTH, joints, names)
        x[row, 1::2] = _by_name(msg, msg.velocity, 'velocity', GROUND_TRUTH, joints, names)
        u[row] = _by_name(msg, msg.effort, 'effort', GROUND_TRUTH, joints, names)[actuated]
    return origin, t, x, u


def _setpoints(msgs: list, origin: int, params: RobotParams) -> list[Setpoint]:
    names = params.joint_names
    entries = sorted(((_stamp_ns(m), k, tuple(_by_name(m, m.position, 'position', SETPOINT,
                                                       len(names), names).tolist()))
                      for k, m in enumerate(msgs)),
                     key=lambda entry: entry[:2])
    schedule: list[Setpoint] = []
    for stamp, _, theta in entries:
        setpoint = Setpoint(max(stamp - origin, 0) * 1e-9, theta)
        if schedule and schedule[-1].t == setpoint.t:
            schedule[-1] = setpoint  # a re-send, or superseded at the same instant
        else:
            schedule.append(setpoint)
    return schedule


def _estimates(msgs: list, origin: int, t_end: float,
               params: RobotParams) -> tuple[np.ndarray, np.ndarray] | None:
    if not msgs:
        return None
    stamps = [_stamp_ns(m) for m in msgs]
    index = [k for k in _unique_by_stamp(stamps) if 0 <= (stamps[k] - origin) * 1e-9 <= t_end]
    t_est = (np.asarray([stamps[k] for k in index], dtype=np.int64) - origin) * 1e-9
    names = params.joint_names
    x_est = np.empty((len(index), 2 * len(names)))
    for row, k in enumerate(index):
        msg = msgs[k]
        x_est[row, 0::2] = _by_name(msg, msg.position, 'position', STATE_ESTIMATE, len(names),
                                    names)
        x_est[row, 1::2] = _by_name(msg, msg.velocity, 'velocity', STATE_ESTIMATE, len(names),
                                    names)
    return t_est, x_est


def run_data_from_bag(bag_path: Path, torque_limits: Sequence[float] | None = None,
                      namespace: str = '', params: RobotParams | None = None) -> RunData:
    """Build the :class:`~.analysis.RunData` of the run recorded in ``bag_path``.

    Parameters
    ----------
    bag_path : Path
        rosbag2 bag directory (MCAP or sqlite3).
    torque_limits : (2,) sequence of float
        Actuator limits |T1|, |T2| [N·m] (for the chatter metric); default the robot's (the
        paper's: :data:`~brachiation_model.TORQUE_LIMITS`).
    namespace : str
        Namespace the run's relative topics were recorded in (``''``: the root).
    params : RobotParams, optional
        The robot (its joint names, actuated joints and limits); default the paper's.

    Raises
    ------
    BagError
        The bag cannot be read, a required topic (ground truth, setpoint) is missing or empty
        (the message names it), a topic has an unexpected type, or a message lacks joint values.
    """
    return run_data_from_messages(_read_topics(Path(bag_path), namespace), torque_limits,
                                  params)


def run_data_from_messages(messages: dict[str, list],
                           torque_limits: Sequence[float] | None = None,
                           params: RobotParams | None = None) -> RunData:
    """Build the :class:`~.analysis.RunData` from messages keyed by short topic name.

    The messages may be rosbags' deserialized ones (from a bag) or rclpy's (collected live by a
    subscriber): both carry the same fields. Required topics must be present and non-empty.
    ``params`` (default the paper's robot) names the joints; ``torque_limits`` default its limits.
    """
    params = RobotParams() if params is None else params
    torque_limits = params.torque_limits if torque_limits is None else torque_limits
    for topic in REQUIRED_TOPICS:
        if not messages.get(topic):
            raise BagError(f'no messages on required topic {topic}')
    origin, t, x, u = _ground_truth(messages[GROUND_TRUTH], params)
    estimates = _estimates(messages.get(STATE_ESTIMATE, []), origin, float(t[-1]), params)
    run = RunData(t=t, x=x, u=u, setpoints=_setpoints(messages[SETPOINT], origin, params),
                  torque_limits=tuple(float(v) for v in torque_limits),
                  passive_joints=tuple(params.passive_joints))
    if estimates is not None:
        run.t_est, run.x_est = estimates
    if messages.get(CONTROLLER_STATUS):
        active = [m for m in messages[CONTROLLER_STATUS] if m.mode == MODE_ACTIVE]
        run.solve_time_us = np.array([m.solve_time_us for m in active], dtype=float)
        run.riccati_ok = np.array([bool(m.riccati_ok) for m in active], dtype=bool)
    return run
