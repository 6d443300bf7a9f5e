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

from brachiation_common import topics
from brachiation_common.topics import CONTROLLER_STATUS, GROUND_TRUTH, SETPOINT, STATE_ESTIMATE
from brachiation_experiments.analysis import RunData
from brachiation_experiments.bagio import BagError, read_raw, typestore
from brachiation_experiments.cdr_columns import LayoutGroup, decode_columns
from brachiation_model import RobotParams
from brachiation_model.paper import Setpoint

#: Topics a run records (:mod:`brachiation_common.topics`; relative names resolve in the
#: recorder's namespace). Analysis needs :data:`REQUIRED_TOPICS`; the estimate and the status are
#: used when present; the rest are for inspection.
TOPICS = tuple(topics.recorded_types())
REQUIRED_TOPICS = (GROUND_TRUTH, SETPOINT)
MESSAGE_TYPES = {name: topics.by_name(name).type
                 for name in (GROUND_TRUTH, SETPOINT, STATE_ESTIMATE, CONTROLLER_STATUS)}
MODE_ACTIVE = 1  # brachiation_msgs/ControllerStatus.MODE_ACTIVE


#: Numeric fields read per topic (header stamps and the values the analysis uses).
_STAMP = ('header.stamp.sec', 'header.stamp.nanosec')
FIELDS = {GROUND_TRUTH: _STAMP + ('position', 'velocity', 'effort'),
          SETPOINT: _STAMP + ('position',),
          STATE_ESTIMATE: _STAMP + ('position', 'velocity'),
          CONTROLLER_STATUS: ('mode', 'solve_time_us', 'riccati_ok')}


class TopicColumns:
    """The messages of one topic as numpy columns, in receive order.

    Built from a bag's serialized messages (:func:`~.cdr_columns.decode_columns`, one
    :class:`~.cdr_columns.LayoutGroup` per message layout) or from message objects
    (:meth:`from_messages`: rclpy's, collected live). ``count`` messages in all.
    """

    def __init__(self, topic: str, count: int, groups: list[LayoutGroup]) -> None:
        self.topic = topic
        self.count = count
        self.groups = groups

    @classmethod
    def from_messages(cls, topic: str, messages: Sequence[object]) -> 'TopicColumns':
        """Columns of message objects (any with the fields of :data:`FIELDS`)."""
        paths = FIELDS[topic]
        sequences = [p for p in paths if p in ('position', 'velocity', 'effort')]
        by_layout: dict[tuple, list[int]] = {}
        for index, msg in enumerate(messages):
            names = tuple(getattr(msg, 'name', ()))
            by_layout.setdefault((names, *(len(getattr(msg, p)) for p in sequences)),
                                 []).append(index)
        groups = []
        for (names, *_), indices in by_layout.items():
            numbers = {}
            for path in paths:
                values = [messages[i] for i in indices]
                for part in path.split('.'):
                    values = [getattr(v, part) for v in values]
                numbers[path] = np.array(values, dtype=float if path in sequences else None)
            groups.append(LayoutGroup(np.asarray(indices, dtype=np.int64), numbers,
                                      {'name': list(names)}))
        return cls(topic, len(messages), groups)

    def scalar(self, path: str) -> np.ndarray:
        """Field ``path`` of every message, shape (count,)."""
        out = None
        for group in self.groups:
            column = group.numbers[path]
            if out is None:
                out = np.empty(self.count, dtype=column.dtype)
            out[group.indices] = column
        return np.empty(0) if out is None else out

    def stamps_ns(self) -> np.ndarray:
        """Header stamps [ns] (int64), shape (count,)."""
        return (self.scalar('header.stamp.sec').astype(np.int64) * 1_000_000_000
                + self.scalar('header.stamp.nanosec').astype(np.int64))

    def joint_values(self, field: str, joint_names: Sequence[str],
                     count: int | None = None) -> np.ndarray:
        """The first ``count`` values of ``field`` in ``joint_names`` order, shape (count, n).

        Taken by name in messages that name all of ``joint_names`` (as many names as values),
        else in message order. ``count`` defaults to ``len(joint_names)``.

        Raises
        ------
        BagError
            A message has fewer than ``count`` values (the text gives its stamp).
        """
        count = len(joint_names) if count is None else count
        out = np.empty((self.count, count))
        for group in self.groups:
            values = group.numbers[field]
            names = list(group.strings.get('name', ()))
            if len(names) == values.shape[1] and set(joint_names) <= set(names):
                values = values[:, [names.index(name) for name in joint_names]]
            if values.shape[1] < count:
                stamp = (int(group.numbers['header.stamp.sec'][0]) * 1_000_000_000
                         + int(group.numbers['header.stamp.nanosec'][0]))
                raise BagError(f'{self.topic}: message stamped {stamp} ns has '
                               f'{values.shape[1]} {field} values, expected {count}')
            out[group.indices] = values[:, :count]
        return out


def _full_name(topic: str, namespace: str) -> str:
    if topic.startswith('/'):
        return topic
    return f"{namespace.rstrip('/')}/{topic}" if namespace else f'/{topic}'


def read_columns(bag_path: Path, namespace: str = '') -> dict[str, TopicColumns]:
    """The analysed topics of a bag as columns, keyed by the short topic name.

    Raises
    ------
    BagError
        The bag cannot be opened or read, a topic has an unexpected type, or a required topic
        (:data:`REQUIRED_TOPICS`) has no message.
    """
    store = typestore()
    topic_of = {_full_name(topic, namespace): topic for topic in MESSAGE_TYPES}
    raws: dict[str, list[bytes]] = {topic: [] for topic in MESSAGE_TYPES}
    for connection, _, raw in read_raw(bag_path, topic_of):
        topic = topic_of['/' + connection.topic.lstrip('/')]
        if connection.msgtype != MESSAGE_TYPES[topic]:
            raise BagError(f'{bag_path}: topic {connection.topic} has type '
                           f'{connection.msgtype}, expected {MESSAGE_TYPES[topic]}')
        raws[topic].append(raw)
    try:
        columns = {topic: TopicColumns(topic, len(raw_list), decode_columns(
                       raw_list, MESSAGE_TYPES[topic], store, FIELDS[topic]))
                   for topic, raw_list in raws.items()}
    except ValueError as error:
        raise BagError(f'cannot read bag {bag_path}: {error}') from error
    for topic in REQUIRED_TOPICS:
        if not columns[topic].count:
            raise BagError(f'{bag_path}: no messages on required topic '
                           f'{_full_name(topic, namespace)}')
    return columns


def _unique_by_stamp(stamps: np.ndarray) -> np.ndarray:
    """Indices that sort ``stamps`` (stably), keeping the last received of equal stamps."""
    order = np.argsort(stamps, kind='stable')
    sorted_stamps = stamps[order]
    keep = np.append(sorted_stamps[1:] != sorted_stamps[:-1], True)
    return order[keep]


def _ground_truth(columns: TopicColumns, params: RobotParams) -> tuple[int, np.ndarray,
                                                                       np.ndarray, np.ndarray]:
    stamps = columns.stamps_ns()
    index = _unique_by_stamp(stamps)
    origin = int(stamps[index[0]])
    t = (stamps[index] - origin) * 1e-9
    names = params.joint_names
    x = np.empty((len(index), 2 * len(names)))
    x[:, 0::2] = columns.joint_values('position', names)[index]
    x[:, 1::2] = columns.joint_values('velocity', names)[index]
    u = np.ascontiguousarray(
        columns.joint_values('effort', names)[index][:, list(params.actuated_joints)])
    return origin, t, x, u


def _setpoints(columns: TopicColumns, origin: int, params: RobotParams) -> list[Setpoint]:
    stamps = columns.stamps_ns()
    angles = columns.joint_values('position', params.joint_names)
    schedule: list[Setpoint] = []
    for k in np.lexsort((np.arange(columns.count), stamps)):
        setpoint = Setpoint(max(int(stamps[k]) - origin, 0) * 1e-9, tuple(angles[k].tolist()))
        if schedule and schedule[-1].t == setpoint.t:
            schedule[-1] = setpoint  # a re-send, or superseded at the same instant
        else:
            schedule.append(setpoint)
    return schedule


def _estimates(columns: TopicColumns, origin: int, t_end: float,
               params: RobotParams) -> tuple[np.ndarray, np.ndarray] | None:
    if not columns.count:
        return None
    stamps = columns.stamps_ns()
    index = _unique_by_stamp(stamps)
    t_all = (stamps[index] - origin) * 1e-9
    index = index[(t_all >= 0) & (t_all <= t_end)]
    names = params.joint_names
    x_est = np.empty((len(index), 2 * len(names)))
    x_est[:, 0::2] = columns.joint_values('position', names)[index]
    x_est[:, 1::2] = columns.joint_values('velocity', names)[index]
    return (stamps[index] - origin) * 1e-9, x_est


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
    return run_data_from_columns(read_columns(Path(bag_path), namespace), torque_limits,
                                 params)


def run_data_from_messages(messages: dict[str, list],
                           torque_limits: Sequence[float] | None = None,
                           params: RobotParams | None = None) -> RunData:
    """Build the :class:`~.analysis.RunData` from message objects keyed by short topic name
    (rclpy's, collected live by a subscriber; those of :data:`FIELDS`' topics are used).
    ``params`` (default the paper's robot) names the joints; ``torque_limits`` default its limits.
    """
    return run_data_from_columns({topic: TopicColumns.from_messages(topic, messages.get(topic, []))
                                  for topic in FIELDS}, torque_limits, params)


def run_data_from_columns(columns: dict[str, TopicColumns],
                          torque_limits: Sequence[float] | None = None,
                          params: RobotParams | None = None) -> RunData:
    """Build the :class:`~.analysis.RunData` from the topics' columns (:func:`read_columns`).

    Required topics must be present and non-empty. ``params`` (default the paper's robot) names
    the joints; ``torque_limits`` default its limits.
    """
    params = RobotParams() if params is None else params
    torque_limits = params.torque_limits if torque_limits is None else torque_limits
    for topic in REQUIRED_TOPICS:
        if topic not in columns or not columns[topic].count:
            raise BagError(f'no messages on required topic {topic}')
    origin, t, x, u = _ground_truth(columns[GROUND_TRUTH], params)
    estimates = None
    if STATE_ESTIMATE in columns:
        estimates = _estimates(columns[STATE_ESTIMATE], origin, float(t[-1]), params)
    run = RunData(t=t, x=x, u=u, setpoints=_setpoints(columns[SETPOINT], origin, params),
                  torque_limits=tuple(float(v) for v in torque_limits),
                  passive_joints=tuple(params.passive_joints))
    if estimates is not None:
        run.t_est, run.x_est = estimates
    status = columns.get(CONTROLLER_STATUS)
    if status is not None and status.count:
        active = status.scalar('mode') == MODE_ACTIVE
        run.solve_time_us = status.scalar('solve_time_us')[active].astype(float)
        run.riccati_ok = status.scalar('riccati_ok')[active].astype(bool)
    return run
