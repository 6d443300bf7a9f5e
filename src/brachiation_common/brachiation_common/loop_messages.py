"""The loop's messages read from and written as serialized bytes (ROS-free: :mod:`.cdr`).

Every control tick carries a measurement (``sensor_msgs/JointState``), an estimate
(``brachiation_msgs/StateEstimate``), a command (``std_msgs/Float64MultiArray``) and the
controller's status (``brachiation_msgs/ControllerStatus``) between the nodes and the recorder.
The nodes subscribe to them raw and publish them as bytes (why: :mod:`.cdr`). A message is a
view: a named tuple with the message's own field names, in its declaration order
(``msg.header.stamp.sec``, ``msg.name``, ``msg.position`` ...; sequences as tuples), so the
checks of :mod:`.conversions` read a view exactly as they read a message. Each view's
:data:`SCHEMAS` entry names the CDR reader/writer method of every field, the one description
both :func:`read_message` and :func:`message_bytes` follow. Other publishers and subscribers
are unaffected: the bytes on the wire are the message's CDR either way.

A view is read in full or refused: :class:`~.cdr.CdrFormatError` (a ``ValueError``) for bytes
that are not a message of that type (truncated, sequences longer than the bytes, a string
without its NUL); the values themselves are checked by the caller, as before.
"""
from __future__ import annotations

from functools import partial
from typing import NamedTuple, Sequence

from brachiation_common.cdr import (CdrFormatError, CdrReader, CdrWriter, Header,
                                    MultiArrayLayout, Stamp)

__all__ = ['CdrFormatError', 'ControllerStatusView', 'Float64ArrayView', 'Header',
           'JointStateView', 'MultiArrayLayout', 'SCHEMAS', 'Stamp', 'StateEstimateView',
           'message_bytes', 'read_controller_status', 'read_float64_array', 'read_joint_state',
           'read_message', 'read_state_estimate', 'stamp_parts']


class JointStateView(NamedTuple):
    """``sensor_msgs/JointState``."""

    header: Header
    name: Sequence[str]
    position: Sequence[float]
    velocity: Sequence[float] = ()
    effort: Sequence[float] = ()


class StateEstimateView(NamedTuple):
    """``brachiation_msgs/StateEstimate`` (units: the message's definition)."""

    header: Header
    name: Sequence[str]
    position: Sequence[float]
    velocity: Sequence[float]
    covariance: Sequence[float]
    innovation: Sequence[float]
    health: int
    healthy: bool
    theta: float
    step: int
    message: str


class ControllerStatusView(NamedTuple):
    """``brachiation_msgs/ControllerStatus`` (units: the message's definition)."""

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
    """``std_msgs/Float64MultiArray`` (the loop's commands carry an empty layout)."""

    layout: MultiArrayLayout
    data: Sequence[float]


#: view type -> the CdrReader / CdrWriter method of each field, in declaration order
SCHEMAS = {
    JointStateView: ('header', 'strings', 'float64s', 'float64s', 'float64s'),
    StateEstimateView: ('header', 'strings', 'float64s', 'float64s', 'float64s', 'float64s',
                        'uint8', 'boolean', 'float64', 'uint64', 'string'),
    ControllerStatusView: ('header', 'uint8', 'string', 'uint64', 'uint32', 'boolean',
                           'boolean', 'uint32', 'float64', 'float64', 'uint32', 'float64',
                           'float64', 'float64s', 'uint32', 'uint32', 'float64', 'float64s',
                           'float64s', 'float64s', 'booleans', 'string'),
    Float64ArrayView: ('multiarray_layout', 'float64s'),
}


#: view type -> the unbound CdrReader / CdrWriter methods of its fields (no lookup per message)
_READERS = {view: tuple(getattr(CdrReader, kind) for kind in kinds)
            for view, kinds in SCHEMAS.items()}
_WRITERS = {view: tuple(getattr(CdrWriter, kind) for kind in kinds)
            for view, kinds in SCHEMAS.items()}


def stamp_parts(seconds: float) -> Stamp:
    """A time [s] (≥ 0) as a stamp: whole seconds and nanoseconds, rounded to the nearest
    nanosecond."""
    return Stamp(*divmod(int(round(seconds * 1e9)), 1_000_000_000))


def read_message(view: type, data: bytes):
    """The message ``view`` (a type of :data:`SCHEMAS`) read from its serialized ``data``.

    Raises
    ------
    CdrFormatError
        The bytes are not such a message.
    """
    reader = CdrReader(data)
    return view(*[read(reader) for read in _READERS[view]])


def message_bytes(message) -> bytes:
    """The serialized bytes (CDR) of a view of :data:`SCHEMAS`."""
    writer = CdrWriter()
    for write, value in zip(_WRITERS[type(message)], message):
        write(writer, value)
    return writer.bytes()


read_joint_state = partial(read_message, JointStateView)
read_state_estimate = partial(read_message, StateEstimateView)
read_controller_status = partial(read_message, ControllerStatusView)
read_float64_array = partial(read_message, Float64ArrayView)
