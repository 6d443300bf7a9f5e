"""Conversions between ROS messages and numpy arrays, with the checks done at the edge.

Every ``*_from_*`` function raises :class:`MessageError` with a reason a log line can carry; the
nodes reject the message, log the reason, count it in their status and keep their last good data.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Optional, Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from brachiation_common.loop_messages import stamp_parts
from brachiation_common.trajectory_cdr import (TrajectoryDecoder, TrajectoryFormatError,
                                               TrajectoryPoints, joint_order)
from brachiation_model.state_ranges import state_range_problem


class MessageError(ValueError):
    """An incoming message the node cannot use; the text says why."""


def seconds_to_stamp(seconds: float) -> Time:
    """``builtin_interfaces/Time`` for a time in seconds (≥ 0; :func:`.loop_messages.stamp_parts`)."""
    sec, nanosec = stamp_parts(seconds)
    return Time(sec=sec, nanosec=nanosec)


def set_stamp(stamp: Time, seconds: float) -> None:
    """Set a ``builtin_interfaces/Time`` in place to a time in seconds (≥ 0); as
    :func:`seconds_to_stamp`, without allocating a message on a hot path."""
    stamp.sec, stamp.nanosec = stamp_parts(seconds)


def stamp_to_seconds(stamp: Time) -> float:
    """Seconds of a ``builtin_interfaces/Time``."""
    return stamp.sec + stamp.nanosec * 1e-9


def _values_by_name(msg_names: Sequence[str], values: Sequence[float], wanted: Sequence[str],
                    field: str, allow_nonfinite: bool = False) -> np.ndarray:
    if len(values) != len(msg_names):
        raise MessageError(
            f'{field} has {len(values)} values for {len(msg_names)} joint names')
    if list(msg_names) == list(wanted):  # the usual case: our own order, nothing to look up
        result = np.array(values, dtype=float)
        # Python's isfinite on a few floats: a third of numpy's isfinite(...).all() here.
        if not allow_nonfinite and not all(map(math.isfinite, result.tolist())):
            raise MessageError(f'non-finite {field} {result.tolist()}')
        return result
    order = joint_order(msg_names, wanted, MessageError)
    result = np.array([values[i] for i in order], dtype=float)
    if not allow_nonfinite and not np.isfinite(result).all():
        raise MessageError(f'non-finite {field} {result.tolist()}')
    return result


def joint_positions(msg: JointState, joint_names: Sequence[str],
                    allow_nonfinite: bool = False) -> np.ndarray:
    """Positions of ``joint_names`` (in that order) from a JointState that may list them in any order.

    ``allow_nonfinite`` keeps NaN/Inf positions (a consumer that treats them as a missing
    measurement); the name checks apply either way.

    Raises
    ------
    MessageError
        Unknown, missing or duplicate names, a length mismatch, or (unless ``allow_nonfinite``)
        NaN/Inf positions.
    """
    return _values_by_name(msg.name, msg.position, joint_names, 'position', allow_nonfinite)


def joint_efforts(msg: JointState, joint_names: Sequence[str]) -> np.ndarray:
    """Efforts [N m] of ``joint_names`` (in that order) from a JointState (checks as
    :func:`joint_positions`, non-finite efforts refused)."""
    return _values_by_name(msg.name, msg.effort, joint_names, 'effort')


def joint_positions_velocities(msg: JointState, joint_names: Sequence[str]
                               ) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities of ``joint_names`` from a JointState (checks as above)."""
    positions = _values_by_name(msg.name, msg.position, joint_names, 'position')
    velocities = _values_by_name(msg.name, msg.velocity, joint_names, 'velocity')
    return positions, velocities


def state_vector(msg, joint_names: Sequence[str]) -> np.ndarray:
    """``x = [q1, w1, q2, w2, q3, w3]`` (6,) from a message with positions and velocities by
    name (a StateEstimate or JointState; checks as :func:`joint_positions_velocities`), within
    the robot's state range (:func:`brachiation_model.state_ranges.state_range_problem`, the
    estimator's and the controller's bounds)."""
    positions, velocities = joint_positions_velocities(msg, joint_names)
    x = np.empty(2 * len(joint_names))
    x[0::2], x[1::2] = positions, velocities
    problem = state_range_problem(x)
    if problem is not None:
        raise MessageError(problem)
    return x


def joint_state_msg(joint_names: Sequence[str], stamp: Time, positions: Sequence[float],
                    velocities: Sequence[float] = (), efforts: Sequence[float] = ()) -> JointState:
    """A JointState with the given fields (empty sequences stay empty)."""
    msg = JointState()
    msg.header.stamp = stamp
    msg.name = list(joint_names)
    msg.position = [float(v) for v in positions]
    msg.velocity = [float(v) for v in velocities]
    msg.effort = [float(v) for v in efforts]
    return msg


def efforts_from_msg(msg: Float64MultiArray, length: int) -> np.ndarray:
    """The ``length`` finite values of an effort command, or :class:`MessageError`."""
    if len(msg.data) != length:
        raise MessageError(f'expected {length} efforts, got {len(msg.data)}')
    floats = [float(v) for v in msg.data]
    if not all(map(math.isfinite, floats)):  # cheaper than numpy on a few values
        raise MessageError(f'non-finite efforts {floats}')
    return np.array(floats)


def efforts_msg(values: Sequence[float]) -> Float64MultiArray:
    """A Float64MultiArray carrying ``values`` (the JointGroupEffortController command)."""
    return Float64MultiArray(data=[float(v) for v in values])


# GripperState's status constants (brachiation_msgs/GripperState; kept here so this module does
# not import brachiation_msgs, which the build of the messages may not have produced yet).
GRIPPER_HANGING, GRIPPER_DOUBLE_SUPPORT, GRIPPER_FALL = 0, 1, 2
GRIPPER_NO_BAR = -1
GRIPPER_NAMES = ('A', 'B')
MAX_ABS_PIVOT = 1.0e4   # [m] |pivot| beyond this is no bar of any ladder (a garbage value)


class GripperReading(NamedTuple):
    """A checked ``brachiation_msgs/GripperState``: ``status`` one of ``GRIPPER_*``, ``fallen``
    (status is a fall), ``holding`` 'A' / 'B' ('' after a fall), ``pivot`` (x, y) [m] (NaN after
    a fall), ``bar_a`` / ``bar_b`` (``GRIPPER_NO_BAR``: none)."""

    status: int
    fallen: bool
    holding: str
    pivot: tuple
    bar_a: int
    bar_b: int


def gripper_reading(msg, bar_count: Optional[int] = None) -> GripperReading:
    """The contact state of a GripperState, checked for consistency, or :class:`MessageError`.

    The simulator fills every field from one contact state (``gripper_messages``), so its
    messages always agree with themselves: ``fallen`` iff ``status == STATUS_FALL``; a fall
    holds no bar; hanging holds exactly the bar of ``holding``; double support holds two bars;
    ``holding`` is 'A' or 'B' unless fallen; ``pivot`` finite and within ``MAX_ABS_PIVOT``
    unless fallen; bar indices below ``bar_count`` (the ladder's size, when known). A message
    that contradicts itself (a rogue or garbled writer) is rejected: one field alone never
    decides (a lone ``fallen: true`` latched a controller off, issue 22).
    """
    status = int(msg.status)
    if status not in (GRIPPER_HANGING, GRIPPER_DOUBLE_SUPPORT, GRIPPER_FALL):
        raise MessageError(f'unknown gripper status {status}')
    fallen = bool(msg.fallen)
    if fallen != (status == GRIPPER_FALL):
        raise MessageError(f'fallen={fallen} contradicts status {status}')
    bar_a, bar_b = int(msg.bar_a), int(msg.bar_b)
    for bar in (bar_a, bar_b):
        if bar != GRIPPER_NO_BAR and (bar < 0 or (bar_count is not None and bar >= bar_count)):
            raise MessageError(f'bar index {bar} outside the ladder '
                               f'({bar_count if bar_count is not None else "?"} bars)')
    held = {name for name, bar in zip(GRIPPER_NAMES, (bar_a, bar_b)) if bar != GRIPPER_NO_BAR}
    if fallen:
        if held:
            raise MessageError(f'a fall with grippers {sorted(held)} on bars')
        return GripperReading(status, True, '', (math.nan, math.nan), bar_a, bar_b)
    holding = str(msg.holding)
    if holding not in GRIPPER_NAMES:
        raise MessageError(f'holding gripper {holding!r} is not one of {GRIPPER_NAMES}')
    expected = {holding} if status == GRIPPER_HANGING else set(GRIPPER_NAMES)
    if held != expected:
        raise MessageError(f'status {status} holding {holding!r} contradicts the bars held '
                           f'{sorted(held)}')
    pivot = tuple(float(v) for v in msg.pivot)
    if len(pivot) != 2 or not all(math.isfinite(v) and abs(v) <= MAX_ABS_PIVOT for v in pivot):
        raise MessageError(f'pivot {list(pivot)} is not a finite (x, y) within '
                           f'{MAX_ABS_PIVOT:g} m')
    return GripperReading(status, False, holding, pivot, bar_a, bar_b)



def trajectory_points(msg: JointTrajectory, joint_names: Sequence[str],
                      max_points: int = 10**9) -> TrajectoryPoints:
    """The points of ``msg`` by joint name, checked: finite values, strictly increasing times.

    Every point must carry positions and velocities for every joint; accelerations and efforts
    are optional, but all points or none (an empty field is "not given"). A message without
    points gives ``times`` of length 0 (the trajectory convention for "stop"). One reading of
    a trajectory in the suite: the message is serialized and read by
    :class:`~brachiation_common.trajectory_cdr.TrajectoryDecoder` (what the controller does
    with the bytes it receives, a bounded number of points per tick).

    Raises
    ------
    MessageError
        Unknown, missing or duplicate joint names, a field of the wrong length, a non-finite
        value, negative or non-increasing ``time_from_start``, more than ``max_points``.
    """
    from rclpy.serialization import serialize_message

    try:
        decoder = TrajectoryDecoder(serialize_message(msg), max_points)
        return decoder.points(joint_names)
    except TrajectoryFormatError as error:
        raise MessageError(str(error)) from None


def seconds_to_duration(seconds: float) -> Duration:
    """``builtin_interfaces/Duration`` for a time span in seconds (>= 0)."""
    nanoseconds = int(round(seconds * 1e9))
    return Duration(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def trajectory_msg(joint_names: Sequence[str], start: float, times: Sequence[float],
                   positions, velocities, accelerations=None, efforts=None) -> JointTrajectory:
    """A JointTrajectory: header stamp ``start`` [s], point ``k`` at ``times[k]`` after it.

    ``positions``, ``velocities`` (N, J); ``accelerations``, ``efforts`` (N, J) or None (left
    empty).
    """
    msg = JointTrajectory()
    msg.header.stamp = seconds_to_stamp(start)
    msg.joint_names = list(joint_names)
    for k, t in enumerate(times):
        point = JointTrajectoryPoint()
        point.positions = [float(v) for v in positions[k]]
        point.velocities = [float(v) for v in velocities[k]]
        if accelerations is not None:
            point.accelerations = [float(v) for v in accelerations[k]]
        if efforts is not None:
            point.effort = [float(v) for v in efforts[k]]
        point.time_from_start = seconds_to_duration(float(t))
        msg.points.append(point)
    return msg
