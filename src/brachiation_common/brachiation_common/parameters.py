"""Node parameters: declaring the specs of :mod:`brachiation_common.parameter_specs` on a node.

Each setting is declared once, on a field of a ROS-free config dataclass
(:func:`brachiation_model.declaration.declared`). :mod:`~brachiation_common.parameter_specs`
(ROS-free) derives the :class:`ParameterSpec` s and builds configs back from values; this module
declares them on an rclpy node (with the ``ParameterDescriptor`` s rclpy enforces itself) and
reads the values back (:func:`declare_parameters`).
"""
from __future__ import annotations

from typing import Any, Iterable

from rclpy.node import Node
from rclpy.parameter import Parameter

from brachiation_model.declaration import GivenValues

from brachiation_common.parameter_specs import (NodeParameterError, ParameterSpec,
                                                config_from_values, full_values, parameter_specs)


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
    """Declare every spec on ``node`` and return ``{name: value}`` (a
    :class:`~brachiation_model.declaration.GivenValues`: the overridden names are the given ones).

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
    values = GivenValues(values, set(node._parameter_overrides) & set(values))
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


__all__ = ['NodeParameterError', 'ParameterSpec', 'config_from_values', 'declare_parameters',
           'full_values', 'parameter_specs', 'Parameter']
