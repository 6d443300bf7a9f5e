"""The estimator node's parameters: :class:`~brachiation_estimator.estimator.EstimatorConfig`'s
declared fields (ROS-free).

The node declares :data:`PARAMETER_SPECS` and builds its configuration with
:func:`configs_from_values`; the offline loop builds the same one from the same values without ROS.
"""
from __future__ import annotations

from brachiation_common.parameter_specs import config_from_values, parameter_specs
from brachiation_common.realtime import REALTIME_SPECS
from brachiation_estimator.estimator import EstimatorConfig

__all__ = ['PARAMETER_SPECS', 'configs_from_values']

PARAMETER_SPECS = (parameter_specs(EstimatorConfig)
                   + REALTIME_SPECS)


def configs_from_values(values: dict) -> EstimatorConfig:
    """The estimator's configuration from declared parameter values."""
    return config_from_values(EstimatorConfig, values)
