"""The estimator node's parameters: :class:`~brachiation_estimator.estimator.EstimatorConfig`'s
declared fields and the node's publishing (:class:`EstimatorNodeSettings`), ROS-free.

The node declares :data:`PARAMETER_SPECS` and builds its configuration with
:func:`configs_from_values`; the offline loop builds the same one from the same values without ROS.
"""
from __future__ import annotations

from dataclasses import dataclass

from brachiation_common.parameter_specs import config_from_values, parameter_specs
from brachiation_common.realtime import REALTIME_SPECS
from brachiation_estimator.estimator import EstimatorConfig
from brachiation_model.declaration import declared

__all__ = ['EstimatorNodeSettings', 'PARAMETER_SPECS', 'configs_from_values',
           'node_settings_from_values']


@dataclass(frozen=True)
class EstimatorNodeSettings:
    """What the estimator node publishes beside ``state_estimate`` (which goes every step)."""

    # 50 Hz: for plotting tools (the controller and the analysis read state_estimate).
    estimated_joint_states_rate: float = declared(
        50.0, description='estimated_joint_states (the estimate as sensor_msgs/JointState, for '
        "any ROS tool) per second of the measurements' clock, on the grid k / rate; 0: every "
        'step', unit='Hz', low=0.0, high=1e6, ros_name='estimated_joint_states.rate')


PARAMETER_SPECS = (parameter_specs(EstimatorConfig) + parameter_specs(EstimatorNodeSettings)
                   + REALTIME_SPECS)


def configs_from_values(values: dict) -> EstimatorConfig:
    """The estimator's configuration from declared parameter values."""
    return config_from_values(EstimatorConfig, values)


def node_settings_from_values(values: dict) -> EstimatorNodeSettings:
    """The node's publishing settings from declared parameter values."""
    return config_from_values(EstimatorNodeSettings, values)
