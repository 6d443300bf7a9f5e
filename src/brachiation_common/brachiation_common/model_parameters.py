"""The robot model's parameters as one ROS parameter group ``model``, shared by every node.

Declared once, on :class:`brachiation_model.RobotParams` (field metadata); the simulator, the
estimator and the controller all declare ``model.m1 … model.g, model.torque_limits``, so one
``/**: ros__parameters: model: …`` block sets the robot for the whole graph. The simulator's true
plant may differ through its ``plant.mass_scale`` / ``plant.inertia_scale``.
"""
from __future__ import annotations

from typing import Any

from brachiation_model import RobotParams

from .parameters import ParameterSpec, config_from_values, parameter_specs

MODEL_GROUP = 'model'


def model_parameter_specs() -> list[ParameterSpec]:
    """Specs of every :class:`RobotParams` field, under ``model.``."""
    return parameter_specs(RobotParams, MODEL_GROUP + '.')


def robot_params_from(values: dict[str, Any]) -> RobotParams:
    """The :class:`RobotParams` of declared ``model.*`` values, or raise NodeParameterError."""
    return config_from_values(RobotParams, values, MODEL_GROUP + '.')
