"""``trajectory_msgs/JointTrajectory`` read from its serialized (CDR) bytes, a bounded number of
points at a time (ROS-free: ``struct`` and numpy).

Why (issue 22): rclpy's ``deserialize_message`` of a 100 000-point trajectory is one C call of
about 2.3 s holding the GIL (Python objects for every point), then the per-point conversion
another second: a controller that takes a reference on its control thread stops ticking for that
long, whatever thread it is called from. Read from the bytes instead, the work is split: the
header and joint names when the message arrives (:class:`TrajectoryDecoder`), then
:meth:`TrajectoryDecoder.advance` reads at most ``budget`` points per call (the controller calls
it once per tick), and :meth:`TrajectoryDecoder.points` checks and assembles the arrays with
numpy. A message larger than :func:`max_trajectory_bytes` of its limit is refused before any
of it is read.

Layout (OMG CDR, XCDR1, as rmw_fastrtps sends it): a 4-byte encapsulation header (byte 1: 1
little-endian, 0 big-endian), then, each primitive aligned to its size from the end of that
header: ``header`` (int32 sec, uint32 nanosec, string frame_id), ``joint_names`` (uint32
count, strings), ``points`` (uint32 count; each point: four sequences of float64 — positions,
velocities, accelerations, effort — then ``time_from_start``: int32 sec, uint32 nanosec). A
string is a uint32 length counting its NUL, then the bytes.
"""
from __future__ import annotations

import struct
from typing import NamedTuple, Optional, Sequence

import numpy as np

__all__ = ['FIELDS', 'TrajectoryDecoder', 'TrajectoryFormatError', 'TrajectoryPoints',
           'joint_order', 'max_trajectory_bytes', 'point_bytes_max']

FIELDS = ('positions', 'velocities', 'accelerations', 'effort')
_MIN_POINT_BYTES = 4 * 4 + 8   # four empty sequences and the duration


def point_bytes_max(joints: int) -> int:
    """Largest CDR size [bytes] of one point with ``joints`` values in each of its four fields
    (each sequence: length, up to 4 bytes of alignment, the values; the duration)."""
    return 4 * (4 + 4 + 8 * joints) + 8 + 4


def max_trajectory_bytes(max_points: int, joints: int, names_bytes: int = 4096) -> int:
    """The size [bytes] beyond which a message cannot be a trajectory of at most ``max_points``
    points for ``joints`` joints (``names_bytes``: room for the header and joint names)."""
    return 4 + names_bytes + max_points * point_bytes_max(joints)


class TrajectoryFormatError(ValueError):
    """Bytes that are not a usable JointTrajectory; the text says why."""


class TrajectoryPoints(NamedTuple):
    """The points of a ``trajectory_msgs/JointTrajectory``, as arrays in our joint order.

    ``start`` [s] is the header stamp; ``times`` [s] the points' ``time_from_start`` (N,);
    ``positions``, ``velocities`` (N, J) [rad, rad/s]; ``accelerations`` (N, J) [rad/s^2] and
    ``efforts`` (N, J) [N m] are None when the message carries none.
    """

    start: float
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: Optional[np.ndarray]
    efforts: Optional[np.ndarray]


class TrajectoryDecoder:
    """Read a serialized JointTrajectory ``data`` in steps (module docstring).

    Parameters
    ----------
    data : bytes
        The serialized message (CDR with its encapsulation header).
    max_points : int
        More points than this is refused (:class:`TrajectoryFormatError`) as soon as the count
        is read, before any point is.

    Raises
    ------
    TrajectoryFormatError
        Truncated, an unknown encapsulation, a string without its NUL, too many points.
    """

    def __init__(self, data: bytes, max_points: int) -> None:
        self._data = memoryview(data)
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise TrajectoryFormatError('not a CDR-serialized message (encapsulation header)')
        self._order = '<' if data[1] == 1 else '>'
        self._pos = 4
        sec, nanosec = self._read('iI')
        self.start = sec + nanosec * 1e-9
        self.frame_id = self._string()
        (name_count,) = self._read('I')
        if name_count > len(data) // 5:   # every name takes at least 5 bytes
            raise TrajectoryFormatError(f'{name_count} joint names in {len(data)} bytes')
        self.joint_names = [self._string() for _ in range(name_count)]
        (self.count,) = self._read('I')
        if self.count > max_points:
            raise TrajectoryFormatError(
                f'a reference has at most {max_points} points, got {self.count}')
        if self.count * _MIN_POINT_BYTES > len(data) - self._pos:
            raise TrajectoryFormatError(f'{self.count} points cannot fit in {len(data)} bytes')
        self.read = 0
        self._times = np.empty(self.count)
        self._lengths = np.empty((self.count, len(FIELDS)), dtype=np.int64)
        self._values: list[list] = [[] for _ in FIELDS]

    # --- primitives ------------------------------------------------------------------------
    def _align(self, size: int) -> None:
        self._pos += (-(self._pos - 4)) % size

    def _read(self, fmt: str) -> tuple:
        self._align(4)
        size = struct.calcsize(fmt)
        if self._pos + size > len(self._data):
            raise TrajectoryFormatError('truncated message')
        values = struct.unpack_from(self._order + fmt, self._data, self._pos)
        self._pos += size
        return values

    def _string(self) -> str:
        (length,) = self._read('I')
        end = self._pos + length
        if length == 0 or end > len(self._data) or self._data[end - 1] != 0:
            raise TrajectoryFormatError('truncated or unterminated string')
        text = bytes(self._data[self._pos:end - 1]).decode('utf-8', errors='replace')
        self._pos = end
        return text

    def _doubles(self) -> Optional[np.ndarray]:
        (n,) = self._read('I')
        if n == 0:
            return None
        self._align(8)
        end = self._pos + 8 * n
        if end > len(self._data):
            raise TrajectoryFormatError('truncated message')
        values = np.frombuffer(self._data, dtype=self._order + 'f8', count=n, offset=self._pos)
        self._pos = end
        return values

    # --- steps -----------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        """Every point has been read."""
        return self.read == self.count

    def _point(self, k: int) -> tuple:
        """Read point ``k`` at the current position, one field at a time. Returns its layout:
        (size [bytes], lengths, offsets of the four lengths, of the four data, of the duration),
        offsets from the point's start."""
        begin = self._pos
        lengths, length_at, data_at = [], [], []
        for field in range(len(FIELDS)):
            self._align(4)
            length_at.append(self._pos - begin)
            values = self._doubles()
            data_at.append(self._pos - begin - (0 if values is None else 8 * values.size))
            lengths.append(0 if values is None else values.size)
            self._lengths[k, field] = lengths[-1]
            if values is not None:
                self._values[field].append(values[None, :])
        self._align(4)
        duration_at = self._pos - begin
        sec, nanosec = self._read('iI')
        self._times[k] = sec + nanosec * 1e-9
        return self._pos - begin, tuple(lengths), length_at, data_at, duration_at

    def _repeated(self, first: int, stop: int, layouts: list) -> bool:
        """Read points ``first..stop-1`` at once, assuming they repeat ``layouts`` (one layout:
        every point alike; two: alternating, as when a point's size is 4 mod 8), starting at
        the current position. Checks every length where the layout puts it; False (nothing
        read) if any differs or the points would not fit."""
        m = stop - first
        period = sum(layout[0] for layout in layouts)
        index = np.arange(m)
        phase = index % len(layouts)
        starts = self._pos - 4 + (index // len(layouts)) * period
        if len(layouts) == 2:
            starts = starts + phase * layouts[0][0]
        end = int(starts[-1]) + layouts[int(phase[-1])][0] + 4
        if end > len(self._data):
            return False
        body = self._data[4:4 + (len(self._data) - 4) // 8 * 8]
        words = np.frombuffer(self._data[4:4 + (len(self._data) - 4) // 4 * 4],
                              dtype=self._order + 'u4')
        doubles = np.frombuffer(body, dtype=self._order + 'f8')
        lengths = layouts[0][1]
        if any(layout[1] != lengths for layout in layouts):
            return False
        pick = [np.array([layout[k] for layout in layouts]) for k in (2, 3)]
        for field, n in enumerate(lengths):
            if not np.all(words[(starts + pick[0][phase, field]) // 4] == n):
                return False
        for field, n in enumerate(lengths):
            self._lengths[first:stop, field] = n
            if n:
                rows = (starts + pick[1][phase, field]) // 8
                self._values[field].append(doubles[rows[:, None] + np.arange(n)])
        duration = (starts + np.array([layout[4] for layout in layouts])[phase]) // 4
        seconds = words[duration].view(self._order + 'i4').astype(float)
        self._times[first:stop] = seconds + words[duration + 1] * 1e-9
        self._pos = end
        return True

    def advance(self, budget: int) -> bool:
        """Read up to ``budget`` more points; True when every point has been read.

        Points are read one by one until the layout repeats (a point whose size is a multiple
        of 8 bytes, or a pair of points), then the rest of the budget at once with numpy, every
        length checked where the layout puts it (a point that differs is read one by one).
        """
        stop = min(self.count, self.read + max(int(budget), 1))
        layouts: list = []
        previous, tried = None, False
        while self.read < stop:
            if layouts and not tried:
                if self._repeated(self.read, stop, layouts):
                    self.read = stop
                    break
                tried = True   # once per call: a message that breaks it is read point by point
            layout = self._point(self.read)
            self.read += 1
            if layout[0] % 8 == 0:        # the next point starts at the same alignment
                layouts = [layout]
            elif previous is not None and previous[0] % 8 == 4 and previous[1] == layout[1]:
                layouts = [previous, layout]   # sizes 4 + 4 mod 8: the alignment recurs
            else:
                layouts = []
            previous = layout
        return self.done

    def points(self, joint_names: Sequence[str]) -> TrajectoryPoints:
        """The points by joint name (every point read first), checked as ``trajectory_points``.

        Raises
        ------
        TrajectoryFormatError
            Unknown, missing or duplicate joint names, a field of the wrong length or given for
            some points only, a non-finite value, negative or non-increasing times.
        """
        self.advance(self.count - self.read)
        times, count, names = self._times, self.count, self.joint_names
        if count and times[0] < 0.0:
            raise TrajectoryFormatError(f'time_from_start must be >= 0, got {times[0]}')
        if count > 1 and not np.all(np.diff(times) > 0.0):
            raise TrajectoryFormatError('time_from_start must be strictly increasing')
        if not names and count:
            raise TrajectoryFormatError('joint_names is empty')
        if count == 0:
            empty = np.zeros((0, len(joint_names)))
            return TrajectoryPoints(self.start, times, empty, empty.copy(), None, None)
        order = joint_order(names, joint_names)
        arrays = {}
        for field, name in enumerate(FIELDS):
            lengths = self._lengths[:, field]
            required = field < 2
            if not required and not lengths.any():
                arrays[name] = None
                continue
            if not lengths.all():
                raise TrajectoryFormatError(f'every point needs {name}' if required else
                                            f'{name} must be given for every point')
            wrong = lengths != len(names)
            if wrong.any():
                raise TrajectoryFormatError(f'{name} has {int(lengths[wrong][0])} values for '
                                            f'{len(names)} joint names')
            values = np.concatenate(self._values[field]).reshape(count, len(names))
            if not np.isfinite(values).all():
                raise TrajectoryFormatError(f'non-finite {name}')
            arrays[name] = values[:, order]
        return TrajectoryPoints(self.start, times, arrays['positions'], arrays['velocities'],
                                arrays['accelerations'], arrays['effort'])


def joint_order(msg_names: Sequence[str], wanted: Sequence[str],
                error: type = TrajectoryFormatError) -> list:
    """Indices into ``msg_names`` of the joints ``wanted``, in that order (the one name check
    of trajectories here and of joint messages in :mod:`.conversions`).

    Raises
    ------
    error
        (default :class:`TrajectoryFormatError`) Duplicate names, a name not wanted, a wanted
        joint missing.
    """
    index = {name: i for i, name in enumerate(msg_names)}
    if len(index) != len(msg_names):
        raise error(f'duplicate joint names {list(msg_names)}')
    unknown = [name for name in msg_names if name not in wanted]
    if unknown:
        raise error(f'unknown joint names {unknown} (expected {list(wanted)})')
    missing = [name for name in wanted if name not in index]
    if missing:
        raise error(f'missing joints {missing} in {list(msg_names)}')
    return [index[name] for name in wanted]
