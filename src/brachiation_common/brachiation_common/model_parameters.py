"""The robot model's parameters as ROS parameters, shared by the sim, estimator and controller nodes.

Each node declares ``<prefix>.m1 … <prefix>.g`` plus ``<prefix>.inertia_scale`` and
``<prefix>.mass_scale``; the simulator's prefix is ``plant`` (the true robot, may be perturbed),
the estimator's and controller's is ``model`` (their nominal model).
"""
from __future__ import annotations

import dataclasses
from typing import Any

from brachiation_model import ModelParameterError, RobotParams

from .parameters import NodeParameterError, ParameterSpec, float_list

_DEFAULTS = RobotParams()
_UNITS = {'m': 'kg', 'l': 'm', 'I': 'kg*m^2 (0: uniform rod m*l^2/12)', 'b': 'N*m*s', 'g': 'm/s^2'}
_WHAT = {'m': 'mass of link', 'l': 'length of link', 'I': 'inertia about the CoM of link',
         'b': 'viscous friction of joint', 'g': 'gravitational acceleration'}


def model_parameter_specs(prefix: str) -> list[ParameterSpec]:
    """Specs for every :class:`RobotParams` field and the two scale vectors, under ``prefix``."""
    specs = []
    for item in dataclasses.fields(RobotParams):
        kind, number = item.name[0], item.name[1:]
        default = 0.0 if kind == 'I' else float(getattr(_DEFAULTS, item.name))
        specs.append(ParameterSpec(
            f'{prefix}.{item.name}', default,
            f'{_WHAT[kind]} {number} [{_UNITS[kind]}]'.replace('  ', ' '),
            low=0.0, high=1e6))
    specs.append(ParameterSpec(f'{prefix}.inertia_scale', [1.0, 1.0, 1.0],
                               'factors on I1, I2, I3 (e.g. 1.6 = +60 %) [-]'))
    specs.append(ParameterSpec(f'{prefix}.mass_scale', [1.0, 1.0, 1.0],
                               'factors on m1, m2, m3 [-]'))
    return specs


def robot_params_from(values: dict[str, Any], prefix: str) -> RobotParams:
    """Build the (scaled) :class:`RobotParams` from declared values, or raise NodeParameterError."""
    fields = {}
    for item in dataclasses.fields(RobotParams):
        value = float(values[f'{prefix}.{item.name}'])
        fields[item.name] = None if (item.name[0] == 'I' and value == 0.0) else value
    try:
        params = RobotParams(**fields)
        return params.scaled(inertia_scale=float_list(values, f'{prefix}.inertia_scale', 3),
                             mass_scale=float_list(values, f'{prefix}.mass_scale', 3))
    except ModelParameterError as error:
        raise NodeParameterError(f'{prefix}: {error}') from error
