"""Many serialized (CDR) messages of one type decoded at once, field by field, as numpy columns.

Why: a recorded run holds three messages per control tick (120 000 for the 40 s demo); decoded
one by one (``rosbags``' generated deserializers, then a Python loop over the objects) they took
70 % of ``brachiation-analyze``. Messages of one topic almost always share one *layout*: the same
byte length, the same sequence counts, the same strings (joint names, frame id). Such messages
differ only in the bytes of their numbers, which sit at the same offsets in every message; stacked
as the rows of a byte matrix, each numeric field is a column slice viewed as its dtype.

Layout (OMG CDR, XCDR1, as rmw_fastrtps sends it and rosbag2 stores it): a 4-byte encapsulation
header (byte 1: 1 little-endian, 0 big-endian), then the fields in order, each primitive aligned
to its size counted from the end of that header; a string is a uint32 length counting its NUL,
then the bytes; a sequence a uint32 count, then the elements (the first aligned to its size only
when there is one). The field types come from the ``rosbags`` type store (the same definitions its
deserializers are generated from).

Grouping is exact: a message's layout is decided by its length words (string lengths, sequence
counts) read in order from a fixed start. A message whose header, length words and strings are
byte-equal, at the first message's positions, to those of a layout's first message has that
layout (by induction over the length words), so its numbers are at that layout's offsets. A
message that matches no layout yet starts a new one; every message is decoded exactly once.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

__all__ = ['LayoutGroup', 'decode_columns']

_HEADER_BYTES = 4
_PRIMITIVES = {
    'bool': '?', 'byte': 'u1', 'char': 'u1', 'octet': 'u1', 'int8': 'i1', 'uint8': 'u1',
    'int16': 'i2', 'uint16': 'u2', 'int32': 'i4', 'uint32': 'u4', 'int64': 'i8', 'uint64': 'u8',
    'float32': 'f4', 'float64': 'f8',
}
# rosbags' Nodetype values (rosbags.interfaces.Nodetype): BASE, NAME, ARRAY, SEQUENCE
_BASE, _NAME, _ARRAY, _SEQUENCE = 1, 2, 3, 4


@dataclass
class _Layout:
    """Where the numbers of one message layout are, and the bytes that define the layout."""

    length: int
    numbers: dict[str, tuple[int, str, int | None]] = field(default_factory=dict)
    strings: dict[str, str | list[str]] = field(default_factory=dict)
    spans: list[tuple[int, int]] = field(default_factory=list)   # [start, end) of layout bytes

    def key(self, raw: bytes) -> bytes:
        return b''.join(raw[start:end] for start, end in self.spans)


class _Walker:
    """Walks one message's bytes by its type definition, filling a :class:`_Layout`."""

    def __init__(self, store, raw: bytes) -> None:
        self._store = store
        self._raw = raw
        self._order = '<' if raw[1] == 1 else '>'
        self.layout = _Layout(len(raw), spans=[(0, _HEADER_BYTES)])
        self._pos = _HEADER_BYTES

    def _align(self, size: int) -> None:
        self._pos = _HEADER_BYTES + -(-(self._pos - _HEADER_BYTES) // size) * size

    def _count(self) -> int:
        self._align(4)
        start = self._pos
        (count,) = struct.unpack_from(self._order + 'I', self._raw, start)
        self._pos += 4
        self.layout.spans.append((start, self._pos))
        return count

    def _string(self) -> str:
        length = self._count()
        start = self._pos
        self._pos += length
        if length < 1 or self._pos > len(self._raw):
            raise ValueError(f'string of length {length} at byte {start} does not fit')
        self.layout.spans.append((start, self._pos))
        return self._raw[start:self._pos - 1].decode()

    def _numbers(self, path: str, typename: str, count: int | None) -> None:
        dtype = self._order + _PRIMITIVES[typename]
        size = np.dtype(dtype).itemsize
        if count != 0:
            self._align(size)
        self.layout.numbers[path] = (self._pos, dtype, count)
        self._pos += size * (1 if count is None else count)
        if self._pos > len(self._raw):
            raise ValueError(f'{path}: {count} values do not fit in {len(self._raw)} bytes')

    def message(self, typename: str, prefix: str = '') -> None:
        for name, (nodetype, detail) in self._store.get_msgdef(typename).fields:
            path = prefix + name
            if nodetype == _NAME:
                self.message(detail, path + '.')
            elif nodetype == _BASE:
                self._element(path, detail[0], None)
            elif nodetype in (_ARRAY, _SEQUENCE):
                (element_type, element_detail), bound = detail
                count = bound if nodetype == _ARRAY else self._count()
                if element_type == _BASE:
                    self._element(path, element_detail[0], count)
                elif element_type == _NAME:
                    for index in range(count):
                        self.message(element_detail, f'{path}[{index}].')
                else:
                    raise ValueError(f'{path}: nested arrays are not CDR message fields')
            else:
                raise ValueError(f'{path}: unknown field kind {nodetype}')

    def _element(self, path: str, typename: str, count: int | None) -> None:
        if typename == 'string':
            if count is None:
                self.layout.strings[path] = self._string()
            else:
                self.layout.strings[path] = [self._string() for _ in range(count)]
        else:
            self._numbers(path, typename, count)


@dataclass(frozen=True)
class LayoutGroup:
    """The messages of one layout.

    Attributes
    ----------
    indices : ndarray of int, shape (n,)
        Positions of these messages in the input sequence (increasing).
    numbers : dict
        Field path (``'header.stamp.sec'``, ``'position'``) → array, shape (n,) for a scalar
        field, (n, count) for an array or sequence, in native byte order.
    strings : dict
        Field path → the string (or list of strings) every message of the group carries.
    """

    indices: np.ndarray
    numbers: dict[str, np.ndarray]
    strings: dict[str, str | list[str]]


def decode_columns(raws: Sequence[bytes], typename: str, store,
                   fields: Sequence[str] | None = None) -> list[LayoutGroup]:
    """Decode serialized messages of ``typename`` into columns, one group per layout.

    Parameters
    ----------
    raws : sequence of bytes
        CDR payloads with their 4-byte encapsulation header, as a rosbag2 bag stores them.
    typename : str
        ROS type name known to ``store``, e.g. ``'sensor_msgs/msg/JointState'``.
    store : rosbags type store
        Holds the definitions of ``typename`` and its nested types.
    fields : sequence of str, optional
        Numeric field paths to return (all when None).

    Returns
    -------
    list of LayoutGroup
        In the order their first message appears; together they hold every message once.

    Raises
    ------
    ValueError
        A payload shorter than its layout says (a truncated or foreign message).
    """
    layouts: list[_Layout] = []
    keys: list[bytes] = []
    members: list[list[int]] = []
    for index, raw in enumerate(raws):
        for group, layout in enumerate(layouts):
            if len(raw) == layout.length and layout.key(raw) == keys[group]:
                members[group].append(index)
                break
        else:
            walker = _Walker(store, raw)
            walker.message(typename)
            layouts.append(walker.layout)
            keys.append(walker.layout.key(raw))
            members.append([index])
    return [_columns(raws, layout, indices, fields)
            for layout, indices in zip(layouts, members)]


def _columns(raws: Sequence[bytes], layout: _Layout, indices: list[int],
             fields: Sequence[str] | None) -> LayoutGroup:
    rows = np.frombuffer(b''.join(raws[i] for i in indices), dtype=np.uint8).reshape(
        len(indices), layout.length)
    numbers = {}
    for path, (offset, dtype, count) in layout.numbers.items():
        if fields is not None and path not in fields:
            continue
        width = np.dtype(dtype).itemsize * (1 if count is None else count)
        column = np.ascontiguousarray(rows[:, offset:offset + width]).view(dtype)
        column = column.astype(column.dtype.newbyteorder('='), copy=False)
        numbers[path] = column[:, 0] if count is None else column.reshape(len(indices), count)
    return LayoutGroup(np.asarray(indices, dtype=np.int64), numbers, dict(layout.strings))
