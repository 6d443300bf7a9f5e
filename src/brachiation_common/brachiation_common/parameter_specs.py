"""Parameter specs and configs from parameter values: the ROS-free half of node parameters.

Each setting is declared once, on a field of a ROS-free config dataclass
(:func:`brachiation_model.declaration.declared`: description, unit, range, default). This module
derives from it the :class:`ParameterSpec` s a node declares and builds the config back from the
values (:func:`config_from_values`); nested dataclasses are parameter groups (``model.m1``). It
imports no rclpy, so the offline loop, the studies and the benchmark workers build the nodes'
configurations without ROS; :mod:`brachiation_common.parameters` declares the specs on a node.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, TypeVar

from brachiation_model import declaration
from brachiation_model.declaration import ros_default

__all__ = ['NodeParameterError', 'ParameterSpec', 'config_from_values', 'full_values',
           'parameter_specs']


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

    def descriptor(self):
        """Build the ``ParameterDescriptor`` (range only for scalar int/double parameters).

        The one rclpy-side use of a spec: ``rcl_interfaces`` is imported here, not at import.
        """
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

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




def full_values(specs, overrides: dict) -> dict[str, Any]:
    """``{name: value}`` of every spec: its default, replaced by ``overrides`` (what a node
    declaring ``specs`` with these overrides reads back), knowing the overrides as given
    (:class:`~brachiation_model.declaration.GivenValues`)."""
    values = {spec.name: spec.default for spec in specs}
    values.update(overrides)
    return declaration.GivenValues(values, overrides)
