"""OMG CDR (XCDR1, as rmw_fastrtps sends it) read and written with ``struct``: ROS-free.

The loop's messages are read from and written as their serialized bytes on the hot path
(:mod:`.loop_messages`): rclpy's typed ``take`` converts every message into Python objects
and its typed ``publish`` converts them back, about 27 us and 12 us per message on this
machine's EventsExecutor (a ping-pong of JointStates: 104 us per round trip typed, 31 us
raw; docs/performance.md, "Raw messages"), more than the numerics of a node's tick.

Layout: a 4-byte encapsulation header (byte 0: 0, byte 1: 1 little-endian or 0 big-endian,
bytes 2-3: options, 0), then the fields in declaration order, each primitive aligned to its
own size counted from the end of that header. A string is a uint32 length that counts its
terminating NUL, then the bytes and the NUL; a sequence is a uint32 count, then its elements.
Padding bytes are written as zeros (Fast CDR leaves whatever its buffer held there), so a
message written here equals rclpy's ``serialize_message`` of the same message everywhere but in
its padding, and each side reads the other's exactly (test_cdr.py).
"""
from __future__ import annotations

import functools
import struct
from typing import NamedTuple

__all__ = ['CdrFormatError', 'CdrReader', 'CdrWriter', 'Header', 'LITTLE_ENDIAN_HEADER',
           'MultiArrayLayout', 'Stamp', 'string_block']

LITTLE_ENDIAN_HEADER = b'\x00\x01\x00\x00'   # CDR_LE, no options
_ZEROS = bytes(8)
_STRUCTS: dict = {}   # format (with its byte order) -> struct.Struct, made once


def _struct(fmt: str) -> struct.Struct:
    """The compiled ``struct.Struct`` of ``fmt`` (cached: compiling costs more than packing)."""
    compiled = _STRUCTS.get(fmt)
    if compiled is None:
        if len(_STRUCTS) > 256:   # sequences of ever-new lengths (a hostile writer): no growth
            _STRUCTS.clear()
        compiled = _STRUCTS[fmt] = struct.Struct(fmt)
    return compiled


class Stamp(NamedTuple):
    """``builtin_interfaces/Time``: ``sec`` [s] and ``nanosec`` [ns]."""

    sec: int
    nanosec: int


class Header(NamedTuple):
    """``std_msgs/Header``."""

    stamp: Stamp
    frame_id: str


class MultiArrayLayout(NamedTuple):
    """``std_msgs/MultiArrayLayout``: ``dim`` as (label, size, stride) triples, ``data_offset``."""

    dim: tuple = ()
    data_offset: int = 0


class CdrFormatError(ValueError):
    """Bytes that are not a message of the expected type; the text says why."""


class CdrReader:
    """Read the fields of one serialized message in declaration order.

    Parameters
    ----------
    data : bytes
        The serialized message, with its encapsulation header.

    Raises
    ------
    CdrFormatError
        (here and from every read) Not CDR, truncated, a string without its NUL, a sequence
        longer than the bytes left could hold.
    """

    __slots__ = ('_data', '_order', '_pos', '_end')

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise CdrFormatError('not a CDR-serialized message (encapsulation header)')
        self._data = data
        self._order = '<' if data[1] == 1 else '>'
        self._pos = 4
        self._end = len(data)

    def _take(self, fmt: str, size: int, align: int) -> tuple:
        pos = self._pos + (-(self._pos - 4)) % align
        end = pos + size
        if end > self._end:
            raise CdrFormatError('truncated message')
        self._pos = end
        return _struct(self._order + fmt).unpack_from(self._data, pos)

    def uint8(self) -> int:
        """One ``uint8`` (also a ``byte`` / ``char``)."""
        return self._take('B', 1, 1)[0]

    def boolean(self) -> bool:
        """One ``bool`` (a byte; any non-zero value is true)."""
        return self._take('B', 1, 1)[0] != 0

    def uint32(self) -> int:
        """One ``uint32``."""
        return self._take('I', 4, 4)[0]

    def uint64(self) -> int:
        """One ``uint64``."""
        return self._take('Q', 8, 8)[0]

    def float64(self) -> float:
        """One ``float64``."""
        return self._take('d', 8, 8)[0]

    def stamp(self) -> tuple[int, int]:
        """A ``builtin_interfaces/Time``: (sec, nanosec)."""
        return self._take('iI', 8, 4)

    def header(self) -> Header:
        """A ``std_msgs/Header``."""
        return Header(Stamp(*self.stamp()), self.string())

    def multiarray_layout(self) -> MultiArrayLayout:
        """A ``std_msgs/MultiArrayLayout``."""
        (count,) = self._take('I', 4, 4)
        if 13 * count > self._end - self._pos:   # label (>= 5 bytes), size, stride
            raise CdrFormatError(f'{count} layout dimensions cannot fit in {self._end} bytes')
        dims = tuple((self.string(), self.uint32(), self.uint32()) for _ in range(count))
        return MultiArrayLayout(dims, self.uint32())

    def string(self) -> str:
        """One ``string`` (UTF-8; undecodable bytes replaced)."""
        (length,) = self._take('I', 4, 4)
        end = self._pos + length
        if length == 0 or end > self._end or self._data[end - 1] != 0:
            raise CdrFormatError('truncated or unterminated string')
        text = self._data[self._pos:end - 1].decode('utf-8', errors='replace')
        self._pos = end
        return text

    def strings(self) -> tuple[str, ...]:
        """One ``string[]``."""
        (count,) = self._take('I', 4, 4)
        if 5 * count > self._end - self._pos:   # every string takes at least 5 bytes
            raise CdrFormatError(f'{count} strings cannot fit in {self._end} bytes')
        return tuple(self.string() for _ in range(count))

    def _sequence(self, code: str, size: int) -> tuple:
        (count,) = self._take('I', 4, 4)
        if count == 0:
            return ()
        if size * count > self._end - self._pos:
            raise CdrFormatError(f'{count} values cannot fit in {self._end} bytes')
        return self._take(f'{count}{code}', size * count, size)

    def float64s(self) -> tuple[float, ...]:
        """One ``float64[]``."""
        return self._sequence('d', 8)

    def booleans(self) -> tuple[bool, ...]:
        """One ``bool[]``."""
        return tuple(value != 0 for value in self._sequence('B', 1))


@functools.lru_cache(maxsize=64)
def string_block(texts: tuple) -> bytes:
    """A ``string[]`` from a 4-byte aligned position: its count, then each string aligned to 4
    (the layout does not depend on where the block starts, as long as it is aligned)."""
    writer = CdrWriter()
    writer.uint32(len(texts))
    for text in texts:
        writer.string(text)
    return writer.bytes()[len(LITTLE_ENDIAN_HEADER):]


class CdrWriter:
    """Write the fields of one message in declaration order, little-endian; :meth:`bytes` at
    the end. Values are not range-checked beyond what ``struct`` refuses (``struct.error``):
    the caller writes its own, already checked, values."""

    __slots__ = ('_parts', '_pos')

    def __init__(self) -> None:
        self._parts = [LITTLE_ENDIAN_HEADER]
        self._pos = 0   # bytes written after the encapsulation header

    def _put(self, fmt: str, size: int, align: int, *values) -> None:
        pad = (-self._pos) % align
        if pad:
            self._parts.append(_ZEROS[:pad])
        self._parts.append(_struct('<' + fmt).pack(*values))
        self._pos += pad + size

    def uint8(self, value: int) -> None:
        """One ``uint8``."""
        self._put('B', 1, 1, value)

    def boolean(self, value: bool) -> None:
        """One ``bool``."""
        self._put('B', 1, 1, 1 if value else 0)

    def uint32(self, value: int) -> None:
        """One ``uint32``."""
        self._put('I', 4, 4, value)

    def uint64(self, value: int) -> None:
        """One ``uint64``."""
        self._put('Q', 8, 8, value)

    def float64(self, value: float) -> None:
        """One ``float64``."""
        self._put('d', 8, 8, value)

    def stamp(self, sec: int, nanosec: int) -> None:
        """A ``builtin_interfaces/Time``."""
        self._put('iI', 8, 4, sec, nanosec)

    def header(self, header: Header) -> None:
        """A ``std_msgs/Header``."""
        self.stamp(*header.stamp)
        self.string(header.frame_id)

    def multiarray_layout(self, layout: MultiArrayLayout) -> None:
        """A ``std_msgs/MultiArrayLayout``."""
        self.uint32(len(layout.dim))
        for label, size, stride in layout.dim:
            self.string(label)
            self.uint32(size)
            self.uint32(stride)
        self.uint32(layout.data_offset)

    def string(self, text: str) -> None:
        """One ``string`` (UTF-8)."""
        encoded = text.encode('utf-8') + b'\x00'
        self.uint32(len(encoded))
        self._parts.append(encoded)
        self._pos += len(encoded)

    def strings(self, texts) -> None:
        """One ``string[]`` (the bytes of a tuple of texts are made once: joint names)."""
        block = string_block(tuple(texts))
        pad = (-self._pos) % 4
        if pad:
            self._parts.append(_ZEROS[:pad])
        self._parts.append(block)
        self._pos += pad + len(block)

    def _sequence(self, code: str, size: int, values) -> None:
        self.uint32(len(values))
        if len(values):
            self._put(f'{len(values)}{code}', size * len(values), size, *values)

    def float64s(self, values) -> None:
        """One ``float64[]``."""
        self._sequence('d', 8, values)

    def booleans(self, values) -> None:
        """One ``bool[]``."""
        self._sequence('B', 1, [1 if value else 0 for value in values])

    def bytes(self) -> bytes:
        """The serialized message."""
        return b''.join(self._parts)
