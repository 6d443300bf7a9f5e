"""Declare node parameters from typed specs, with descriptors and ranges rclpy enforces itself."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter


class NodeParameterError(ValueError):
    """A parameter value the node cannot run with; the message names the parameter."""


@dataclass(frozen=True)
class ParameterSpec:
    """One declared parameter.

    Parameters
    ----------
    name : str
        Parameter name, dotted for groups (``limits.t1_max``).
    default : bool | int | float | str | list
        Default value; its type is the parameter's type (write ``1.0`` for a double).
    description : str
        Shown by ``ros2 param describe``; state the unit.
    low, high : float, optional
        Inclusive range of a scalar int/double parameter (rclpy rejects values outside).
    read_only : bool
        True for parameters only read at start-up.
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = True

    def descriptor(self) -> ParameterDescriptor:
        """Build the ``ParameterDescriptor`` (range only for scalar int/double parameters)."""
        descriptor = ParameterDescriptor(
            name=self.name, description=self.description, read_only=self.read_only)
        if self.low is not None or self.high is not None:
            low = -math.inf if self.low is None else self.low
            high = math.inf if self.high is None else self.high
            if isinstance(self.default, bool) or not isinstance(self.default, (int, float)):
                raise TypeError(f'parameter {self.name}: a range needs a scalar int/double default')
            if isinstance(self.default, int):
                descriptor.integer_range = [IntegerRange(
                    from_value=int(max(low, -2**63)), to_value=int(min(high, 2**63 - 1)), step=0)]
            else:
                descriptor.floating_point_range = [FloatingPointRange(
                    from_value=float(low), to_value=float(high), step=0.0)]
        return descriptor


def declare_parameters(node: Node, specs: Iterable[ParameterSpec]) -> dict[str, Any]:
    """Declare every spec on ``node`` and return ``{name: value}``.

    Values given by ``--ros-args -p``/``--params-file`` or ``parameter_overrides`` replace the
    defaults; rclpy checks types and ranges and raises on violations, which this function turns
    into :class:`NodeParameterError` naming the parameter.
    """
    values: dict[str, Any] = {}
    for spec in specs:
        try:
            parameter = node.declare_parameter(spec.name, spec.default, spec.descriptor())
        except Exception as error:  # rclpy raises several unrelated types for bad overrides
            raise NodeParameterError(f'parameter {spec.name!r}: {error}') from error
        value = parameter.value
        if isinstance(spec.default, list) and value is not None:
            value = list(value)
        values[spec.name] = value
    return values


def float_list(values: dict[str, Any], name: str, length: int) -> tuple[float, ...]:
    """Return ``values[name]`` as a tuple of ``length`` finite floats, or raise naming ``name``."""
    raw: Sequence[Any] = values[name]
    if len(raw) != length:
        raise NodeParameterError(f'parameter {name!r}: expected {length} values, got {len(raw)}')
    result = tuple(float(v) for v in raw)
    if not all(math.isfinite(v) for v in result):
        raise NodeParameterError(f'parameter {name!r}: values must be finite, got {result}')
    return result


def use_sim_time_parameter(node: Node) -> bool:
    """Value of the standard ``use_sim_time`` parameter (declared by rclpy itself)."""
    return bool(node.get_parameter('use_sim_time').value)


__all__ = ['NodeParameterError', 'ParameterSpec', 'declare_parameters', 'float_list',
           'use_sim_time_parameter', 'Parameter']
