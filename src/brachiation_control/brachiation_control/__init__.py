"""brachiation_control package."""
from .baselines import LqrController, PdGravityController
from .controller_base import ControlOutput, Controller, setpoint_state
from .controller_factory import make_controller
from .controller_config import (ControllerConfig, ControllerConfigError, ControllerInputError,
                                ControllerType, LinearizeAt)
from .hinf_are_solvers import rho_min
from .riccati_types import RiccatiError, RiccatiNoSolutionError, RiccatiShapeError, RiccatiStatus
from .hinf_controller import HInfinityController
from .lyapunov import LyapunovError
from .riccati_solver import HInfRiccatiSolver, RiccatiResult, solve_hinf_are

__all__ = [
    'ControlOutput', 'Controller', 'ControllerConfig', 'ControllerConfigError',
    'ControllerInputError', 'ControllerType', 'HInfinityController', 'LinearizeAt',
    'LqrController', 'PdGravityController', 'make_controller',
    'setpoint_state', 'HInfRiccatiSolver', 'LyapunovError', 'RiccatiError',
    'RiccatiNoSolutionError', 'RiccatiResult', 'RiccatiShapeError', 'RiccatiStatus', 'rho_min',
    'solve_hinf_are',
]
