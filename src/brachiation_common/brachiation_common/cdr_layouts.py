"""Compiled layouts: a message of a known shape read and written by one ``struct`` call.

The CDR of a message depends on its *shape* — the length of each string and sequence — and,
given it, is one fixed ``struct`` format (alignment padding included). The loop's messages keep
their shape from tick to tick (the same joint names, frame and lengths), so
:func:`pack` compiles the format once per shape and then writes a message as ``struct.pack`` of
its values in field order, and :func:`unpack` reads a message whose bytes have the length and
the count fields of the last shape seen, checking every count, string length and terminator,
by ``struct.unpack_from``. Anything else (a new shape, big-endian bytes, a layout with
dimensions) returns None and the caller takes the field-by-field path of :mod:`.cdr`, the
reference both are tested against (test_cdr.py). ROS-free.
"""
from __future__ import annotations

import struct
from typing import Optional

from brachiation_common.cdr import (LITTLE_ENDIAN_HEADER, Header, MultiArrayLayout, Stamp,
                                    string_block)

__all__ = ['pack', 'unpack']

_SCALARS = {'uint8': ('B', 1), 'boolean': ('?', 1), 'uint32': ('I', 4), 'uint64': ('Q', 8),
            'float64': ('d', 8)}
_SEQUENCES = {'float64s': ('d', 8), 'booleans': ('?', 1)}
_COMPILED: dict = {}          # (kinds, shape) -> (Struct, plan)
_LAST: dict = {}              # kinds -> (byte length, Struct, plan, checks) of the last shape read
_NAMES: dict = {}             # string[] block bytes -> the decoded tuple


def _flatten(kinds: tuple, message) -> Optional[tuple]:
    """(shape, values in format order) of ``message``, or None (not compilable)."""
    shape, values = [], []
    for kind, value in zip(kinds, message):
        if kind in _SCALARS:
            values.append(value)
        elif kind in _SEQUENCES:
            shape.append(len(value))
            values.append(len(value))
            values.extend(value)
        elif kind == 'header':
            text = value.frame_id.encode('utf-8') + b'\x00'
            shape.append(len(text))
            values.extend((value.stamp.sec, value.stamp.nanosec, len(text), text))
        elif kind == 'string':
            text = value.encode('utf-8') + b'\x00'
            shape.append(len(text))
            values.extend((len(text), text))
        elif kind == 'strings':
            block = string_block(tuple(value))
            if block not in _NAMES:
                if len(_NAMES) > 256:   # ever-new names (a hostile writer): do not grow
                    _NAMES.clear()
                _NAMES[block] = tuple(value)
            shape.append(len(block))
            values.append(block)
        elif kind == 'multiarray_layout' and not value.dim:
            values.extend((0, value.data_offset))
        else:
            return None
    return tuple(shape), values


def _compile(kinds: tuple, shape: tuple) -> tuple:
    """The Struct of ``shape`` and its plan: per field (kind, first value index, count)."""
    fmt, plan, pos, index, sizes = ['<'], [], 0, 0, iter(shape)

    def put(code: str, size: int, align: int, count: int = 1) -> None:
        nonlocal pos
        pad = -pos % align
        fmt.append('x' * pad + (f'{count}{code}' if count != 1 else code))
        pos += pad + size * count

    for kind in kinds:
        if kind in _SCALARS:
            code, size = _SCALARS[kind]
            put(code, size, size)
            plan.append((kind, index, 1))
            index += 1
        elif kind in _SEQUENCES:
            code, size = _SEQUENCES[kind]
            count = next(sizes)
            put('I', 4, 4)
            if count:
                put(code, size, size, count)
            plan.append((kind, index, count))
            index += 1 + count
        elif kind in ('header', 'string'):
            if kind == 'header':
                put('iI', 8, 4)
            length = next(sizes)
            put('I', 4, 4)
            put('s', 1, 1, length)
            plan.append((kind, index, length))
            index += 4 if kind == 'header' else 2
        elif kind == 'strings':
            length = next(sizes)
            put('s', 1, 4, length)
            plan.append((kind, index, length))
            index += 1
        else:   # multiarray_layout without dimensions
            put('I', 4, 4)
            put('I', 4, 4)
            plan.append((kind, index, 0))
            index += 2
    return struct.Struct(''.join(fmt)), tuple(plan)


def _compiled(kinds: tuple, shape: tuple) -> tuple:
    key = (kinds, shape)
    found = _COMPILED.get(key)
    if found is None:
        if len(_COMPILED) > 256:   # a writer of ever-new shapes: start again, do not grow
            _COMPILED.clear()
        found = _COMPILED[key] = _compile(kinds, shape)
    return found


def pack(kinds: tuple, message) -> Optional[bytes]:
    """The CDR of ``message`` (fields of ``kinds``, a :data:`.loop_messages.SCHEMAS` entry) by
    its compiled shape, or None where it has none (a layout with dimensions)."""
    flat = _flatten(kinds, message)
    if flat is None:
        return None
    compiled, _ = _compiled(kinds, flat[0])
    return LITTLE_ENDIAN_HEADER + compiled.pack(*flat[1])


def learn(kinds: tuple, message, length: int) -> None:
    """Remember the shape of ``message`` (read the long way from ``length`` bytes) for
    :func:`unpack`: the next message of that shape is read by its compiled format."""
    flat = _flatten(kinds, message)
    if flat is None:
        return
    compiled, plan = _compiled(kinds, flat[0])
    if 4 + compiled.size != length:   # not how these bytes were laid out (e.g. bad UTF-8)
        return
    checks = []
    for kind, index, count in plan:
        if kind in _SEQUENCES:
            checks.append((index, count))
        elif kind in ('header', 'string'):
            checks.append((index + (2 if kind == 'header' else 0), count))
    _LAST[kinds] = (length, compiled, plan, tuple(checks))


def unpack(kinds: tuple, data: bytes) -> Optional[list]:
    """The field values of ``data`` if it has the last learnt shape (every count, length and
    string terminator checked), else None."""
    last = _LAST.get(kinds)
    if last is None or len(data) != last[0] or data[:2] != b'\x00\x01':
        return None
    _, compiled, plan, checks = last
    values = compiled.unpack_from(data, 4)
    for index, count in checks:
        if values[index] != count:
            return None
    fields = []
    for kind, index, count in plan:
        if kind in _SCALARS:
            fields.append(values[index])
        elif kind in _SEQUENCES:
            fields.append(values[index + 1:index + 1 + count])
        elif kind == 'strings':
            names = _NAMES.get(values[index])
            if names is None:
                return None
            fields.append(names)
        elif kind == 'multiarray_layout':
            fields.append(MultiArrayLayout((), values[index + 1]))
        else:
            text = values[index + (3 if kind == 'header' else 1)]
            if text[-1] != 0:
                return None
            text = text[:-1].decode('utf-8', errors='replace')
            fields.append(Header(Stamp(values[index], values[index + 1]), text)
                          if kind == 'header' else text)
    return fields
