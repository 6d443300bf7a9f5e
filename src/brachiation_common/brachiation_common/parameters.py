"""Node parameters derived from the one declaration of each setting (dataclass field metadata).

Each setting is declared once, on a field of a ROS-free config dataclass
(:func:`brachiation_model.declaration.declared`: description, unit, range, default). This module
derives from it the :class:`ParameterSpec` s a node declares (with the ``ParameterDescriptor`` s rclpy
enforces itself), and builds the config back from the declared values
(:func:`config_from_values`). Nested dataclasses are parameter groups (``model.m1``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, TypeVar

from brachiation_model import declaration
from brachiation_model.declaration import ros_default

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


# Parameters every rclpy node has, which a params file may set.
_RCLPY_PARAMETERS = {'use_sim_time', 'start_type_description_service'}


def _coerced_override(node: Node, spec: ParameterSpec) -> None:
    """Turn an integer override of a double parameter into a double (``r:=1`` means ``1.0``).

    rclpy would raise ``InvalidParameterTypeException`` for ``-p r:=1`` or ``r: 1`` in a YAML
    file; a user means the number. The same for an integer list given for a double list.
    """
    overrides = node._parameter_overrides   # rclpy keeps the CLI/file/constructor values here
    override = overrides.get(spec.name)
    if override is None:
        return
    value = override.value
    if isinstance(spec.default, float) and isinstance(value, int) and not isinstance(value, bool):
        overrides[spec.name] = Parameter(spec.name, value=float(value))
    elif (isinstance(spec.default, list) and spec.default
          and all(isinstance(v, float) for v in spec.default)
          and value is not None and not isinstance(value, (str, bytes, bool))
          and hasattr(value, '__len__') and len(value)
          and all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
        overrides[spec.name] = Parameter(spec.name, value=[float(v) for v in value])


def declare_parameters(node: Node, specs: Iterable[ParameterSpec]) -> dict[str, Any]:
    """Declare every spec on ``node`` and return ``{name: value}``.

    Values given by ``--ros-args -p``/``--params-file`` or ``parameter_overrides`` replace the
    defaults (an integer is accepted for a double); rclpy checks types and ranges and raises on
    violations, which this function turns into :class:`NodeParameterError` naming the parameter.
    An override that names no declared parameter (a typo, or a parameter of another node given
    to all through ``/**``) is reported in a warning that lists the node's parameters: ignored
    silently, a typo would run the node with a value the user did not choose.
    """
    specs = list(specs)
    values: dict[str, Any] = {}
    for spec in specs:
        _coerced_override(node, spec)
        try:
            parameter = node.declare_parameter(spec.name, spec.default, spec.descriptor())
        except Exception as error:  # rclpy raises several unrelated types for bad overrides
            raise NodeParameterError(_rejection(spec, error)) from error
        value = parameter.value
        if isinstance(spec.default, list) and value is not None:
            value = list(value)
        values[spec.name] = value
    known = {spec.name for spec in specs} | _RCLPY_PARAMETERS
    unknown = sorted(set(node._parameter_overrides) - known)
    if unknown:
        node.get_logger().warning(
            f'ignoring unknown parameter(s) {unknown} (a typo, or meant for another node?); '
            f'{node.get_name()} declares: ' + ', '.join(sorted(known - _RCLPY_PARAMETERS)))
    return values


def _rejection(spec: ParameterSpec, error: Exception) -> str:
    """One sentence for a value rclpy refused: the parameter, the value, what is allowed.

    rclpy's own text (``Invalid parameter value (-1.0) for parameter. Reason: Parameter rho out
    of range Min: ..., value: -1.0: rho``) names the parameter last and repeats the value.
    """
    from rclpy.exceptions import InvalidParameterValueException

    text = str(error)
    if isinstance(error, InvalidParameterValueException) and 'out of range' in text:
        value = text.split('value: ', 1)[-1].rsplit(':', 1)[0].strip()
        low = '-inf' if spec.low is None else f'{spec.low:g}'
        high = 'inf' if spec.high is None else f'{spec.high:g}'
        return (f'parameter {spec.name!r}: {value} is out of range, allowed {low} to {high} '
                f'({spec.description})')
    suffix = f': {spec.name}'
    if text.endswith(suffix):   # rclpy's ParameterException appends the name
        text = text[:-len(suffix)]
    return f'parameter {spec.name!r}: {text}'


ConfigT = TypeVar('ConfigT')


def parameter_specs(config_cls: type, prefix: str = '') -> list[ParameterSpec]:
    """The :class:`ParameterSpec` of every declared field of ``config_cls`` (groups recursed).

    The description shown by ``ros2 param describe`` is the declaration's, with its unit and, for
    choices, the allowed values; scalar ranges become descriptor ranges.
    """
    specs: list[ParameterSpec] = []
    for field, decl, name, nested in declaration.parameter_fields(config_cls, prefix):
        if nested is not None:
            specs += parameter_specs(nested, declaration.group_prefix(name, decl, prefix))
            continue
        value = ros_default(field, decl)
        text = decl.description
        if decl.choices is not None:
            text += ': one of ' + ', '.join(repr(c) for c in decl.choices)
        text += f' [{decl.unit}]'
        scalar = isinstance(value, (int, float)) and not isinstance(value, bool)
        high = None if decl.high == math.inf else decl.high
        specs.append(ParameterSpec(name, value, text,
                                   low=decl.low if scalar else None,
                                   high=high if scalar else None))
    return specs


def config_from_values(config_cls: type[ConfigT], values: dict[str, Any], prefix: str = '',
                       **fixed: Any) -> ConfigT:
    """Build ``config_cls`` from declared parameter values (see
    :func:`brachiation_model.declaration.config_from_values`).

    Raises
    ------
    NodeParameterError
        Naming the parameter, for any value the config rejects.
    """
    try:
        return declaration.config_from_values(config_cls, values, prefix, **fixed)
    except (ValueError, TypeError) as error:
        text = f'{prefix}{error}' if prefix else str(error)
        raise NodeParameterError(_with_parameter_name(config_cls, text)) from error


def _with_parameter_name(config_cls: type, text: str) -> str:
    """``text`` (which starts with a field name) prefixed with the parameter's name when the two
    differ (``disturbance_torque`` is set as ``disturbance.torque``): the user typed the latter."""
    for field, _, ros_name, nested in declaration.parameter_fields(config_cls):
        if nested is None and ros_name != field.name and text.startswith(field.name):
            return f'parameter {ros_name!r}: {text}'
    return text


__all__ = ['NodeParameterError', 'ParameterSpec', 'config_from_values', 'declare_parameters',
           'parameter_specs', 'Parameter']
