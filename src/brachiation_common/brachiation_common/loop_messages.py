"""The loop's messages read from and written as serialized bytes (ROS-free: :mod:`.cdr`).

Every control tick carries a measurement (``sensor_msgs/JointState``), an estimate
(``brachiation_msgs/StateEstimate``) and a command (``std_msgs/Float64MultiArray``) between
the three nodes. The nodes subscribe to them raw and publish them as bytes (why:
:mod:`.cdr`); what a callback gets is a view with the message's field names
(``msg.header.stamp.sec``, ``msg.name``, ``msg.position`` ...; sequences as tuples), so the
checks of :mod:`.conversions` read a view exactly as they read a message. Other publishers are
unaffected: the bytes on the wire are the message's CDR either way.

A view is read in full or refused: :class:`~.cdr.CdrFormatError` (a ``ValueError``) for bytes
that are not a message of that type (truncated, sequences longer than the bytes, a string
without its NUL); the values themselves are checked by the caller, as before.
"""
from __future__ import annotations

from typing import NamedTuple, Sequence

from brachiation_common.cdr import CdrFormatError, CdrReader, CdrWriter

__all__ = ['CdrFormatError', 'ControllerStatusView', 'Float64ArrayView', 'Header',
           'JointStateView', 'Stamp', 'StateEstimateView', 'controller_status_bytes',
           'float64_array_bytes', 'joint_state_bytes', 'read_controller_status',
           'read_float64_array', 'read_joint_state', 'read_state_estimate', 'stamp_parts',
           'state_estimate_bytes']


class Stamp(NamedTuple):
    """``builtin_interfaces/Time``: ``sec`` [s] and ``nanosec`` [ns]."""

    sec: int
    nanosec: int


class Header(NamedTuple):
    """``std_msgs/Header``."""

    stamp: Stamp
    frame_id: str


class JointStateView(NamedTuple):
    """``sensor_msgs/JointState`` read from its bytes (sequences as tuples)."""

    header: Header
    name: tuple
    position: tuple
    velocity: tuple
    effort: tuple


class StateEstimateView(NamedTuple):
    """``brachiation_msgs/StateEstimate`` read from its bytes (sequences as tuples)."""

    header: Header
    name: tuple
    position: tuple
    velocity: tuple
    covariance: tuple
    innovation: tuple
    health: int
    healthy: bool
    theta: float
    step: int
    message: str


class ControllerStatusView(NamedTuple):
    """``brachiation_msgs/ControllerStatus``: its fields (units: the message's definition),
    written by :func:`controller_status_bytes` and read back by :func:`read_controller_status`."""

    header: Header
    mode: int
    controller_type: str
    tick: int
    rejected_inputs: int
    riccati_ok: bool
    gain_reused: bool
    riccati_failures: int
    riccati_residual: float
    solve_time_us: float
    solver_iterations: int
    p_min_eigenvalue: float
    rho: float
    gain: Sequence[float]
    gain_rows: int
    gain_cols: int
    lyapunov_value: float
    tracking_error: Sequence[float]
    effort_unclipped: Sequence[float]
    effort: Sequence[float]
    saturated: Sequence[bool]
    message: str


class Float64ArrayView(NamedTuple):
    """``std_msgs/Float64MultiArray`` read from its bytes: its ``data`` (the layout is read
    and checked for form, then dropped: the loop's commands carry none)."""

    data: tuple


def stamp_parts(seconds: float) -> Stamp:
    """A time [s] (≥ 0) as a stamp: whole seconds and nanoseconds, rounded to the nearest
    nanosecond."""
    return Stamp(*divmod(int(round(seconds * 1e9)), 1_000_000_000))


def _header(reader: CdrReader) -> Header:
    sec, nanosec = reader.stamp()
    return Header(Stamp(sec, nanosec), reader.string())


def read_joint_state(data: bytes) -> JointStateView:
    """A ``sensor_msgs/JointState`` from its serialized bytes.

    Raises
    ------
    CdrFormatError
        The bytes are not a JointState.
    """
    reader = CdrReader(data)
    return JointStateView(_header(reader), reader.strings(), reader.float64s(),
                          reader.float64s(), reader.float64s())


def read_state_estimate(data: bytes) -> StateEstimateView:
    """A ``brachiation_msgs/StateEstimate`` from its serialized bytes.

    Raises
    ------
    CdrFormatError
        The bytes are not a StateEstimate.
    """
    reader = CdrReader(data)
    return StateEstimateView(_header(reader), reader.strings(), reader.float64s(),
                             reader.float64s(), reader.float64s(), reader.float64s(),
                             reader.uint8(), reader.boolean(), reader.float64(),
                             reader.uint64(), reader.string())


def read_float64_array(data: bytes) -> Float64ArrayView:
    """A ``std_msgs/Float64MultiArray`` from its serialized bytes.

    Raises
    ------
    CdrFormatError
        The bytes are not a Float64MultiArray.
    """
    reader = CdrReader(data)
    dims = reader.uint32()
    if 13 * dims > len(data):   # a dimension takes at least 13 bytes (label, size, stride)
        raise CdrFormatError(f'{dims} layout dimensions cannot fit in {len(data)} bytes')
    for _ in range(dims):
        reader.string()
        reader.uint32()
        reader.uint32()
    reader.uint32()   # data_offset
    return Float64ArrayView(reader.float64s())


def read_controller_status(data: bytes) -> ControllerStatusView:
    """A ``brachiation_msgs/ControllerStatus`` from its serialized bytes.

    Raises
    ------
    CdrFormatError
        The bytes are not a ControllerStatus.
    """
    r = CdrReader(data)
    return ControllerStatusView(
        _header(r), r.uint8(), r.string(), r.uint64(), r.uint32(), r.boolean(), r.boolean(),
        r.uint32(), r.float64(), r.float64(), r.uint32(), r.float64(), r.float64(),
        r.float64s(), r.uint32(), r.uint32(), r.float64(), r.float64s(), r.float64s(),
        r.float64s(), r.booleans(), r.string())


def _write_header(writer: CdrWriter, sec: int, nanosec: int, frame_id: str) -> None:
    writer.stamp(sec, nanosec)
    writer.string(frame_id)


def joint_state_bytes(sec: int, nanosec: int, frame_id: str, names: Sequence[str],
                      position: Sequence[float], velocity: Sequence[float] = (),
                      effort: Sequence[float] = ()) -> bytes:
    """A serialized ``sensor_msgs/JointState`` (stamp ``sec`` [s] + ``nanosec`` [ns])."""
    writer = CdrWriter()
    _write_header(writer, sec, nanosec, frame_id)
    writer.strings(names)
    writer.float64s(position)
    writer.float64s(velocity)
    writer.float64s(effort)
    return writer.bytes()


def state_estimate_bytes(sec: int, nanosec: int, frame_id: str, names: Sequence[str],
                         position: Sequence[float], velocity: Sequence[float],
                         covariance: Sequence[float], innovation: Sequence[float], health: int,
                         healthy: bool, theta: float, step: int, message: str) -> bytes:
    """A serialized ``brachiation_msgs/StateEstimate`` (fields: the message's definition)."""
    writer = CdrWriter()
    _write_header(writer, sec, nanosec, frame_id)
    writer.strings(names)
    writer.float64s(position)
    writer.float64s(velocity)
    writer.float64s(covariance)
    writer.float64s(innovation)
    writer.uint8(health)
    writer.boolean(healthy)
    writer.float64(theta)
    writer.uint64(step)
    writer.string(message)
    return writer.bytes()


def float64_array_bytes(values: Sequence[float]) -> bytes:
    """A serialized ``std_msgs/Float64MultiArray`` with an empty layout and ``data = values``
    (the JointGroupEffortController command)."""
    writer = CdrWriter()
    writer.uint32(0)   # layout.dim: none
    writer.uint32(0)   # layout.data_offset
    writer.float64s(values)
    return writer.bytes()


def controller_status_bytes(status: ControllerStatusView) -> bytes:
    """A serialized ``brachiation_msgs/ControllerStatus``."""
    w = CdrWriter()
    stamp = status.header.stamp
    _write_header(w, stamp.sec, stamp.nanosec, status.header.frame_id)
    w.uint8(status.mode)
    w.string(status.controller_type)
    w.uint64(status.tick)
    w.uint32(status.rejected_inputs)
    w.boolean(status.riccati_ok)
    w.boolean(status.gain_reused)
    w.uint32(status.riccati_failures)
    w.float64(status.riccati_residual)
    w.float64(status.solve_time_us)
    w.uint32(status.solver_iterations)
    w.float64(status.p_min_eigenvalue)
    w.float64(status.rho)
    w.float64s(status.gain)
    w.uint32(status.gain_rows)
    w.uint32(status.gain_cols)
    w.float64(status.lyapunov_value)
    w.float64s(status.tracking_error)
    w.float64s(status.effort_unclipped)
    w.float64s(status.effort)
    w.booleans(status.saturated)
    w.string(status.message)
    return w.bytes()
