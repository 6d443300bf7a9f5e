"""brachiation_estimator package."""

from .estimator import EstimateStep, EstimatorConfig, RejectReason, StateEstimator, StepEvent
from .filter_config import FilterConfig, FilterConfigError
from .hinf_filter import HInfinityKalmanFilter
from .hinf_recursion import (
    FilterHealth, FilterInputError, UpdateInfo, discretize_jacobian, discretize_process_noise,
    hinf_predict, hinf_update, measurement_matrix)

__all__ = [
    'EstimateStep', 'EstimatorConfig', 'RejectReason', 'StateEstimator', 'StepEvent',
    'FilterConfig', 'FilterConfigError', 'FilterHealth', 'FilterInputError',
    'HInfinityKalmanFilter', 'UpdateInfo', 'hinf_predict', 'hinf_update',
    'discretize_jacobian', 'discretize_process_noise', 'measurement_matrix',
]
