"""brachiation_control package."""
from .controllers import (ControlOutput, Controller, ControllerConfig, ControllerConfigError,
                          ControllerInputError, ControllerType, HInfinityController, LinearizeAt,
                          LqrController, PdGravityController, chatter_fraction, make_controller)
from .riccati import (HInfRiccatiSolver, RiccatiError, RiccatiNoSolutionError, RiccatiResult,
                      RiccatiShapeError, RiccatiStatus, rho_min, solve_hinf_are)

__all__ = [
    'ControlOutput', 'Controller', 'ControllerConfig', 'ControllerConfigError',
    'ControllerInputError', 'ControllerType', 'HInfinityController', 'LinearizeAt',
    'LqrController', 'PdGravityController', 'chatter_fraction', 'make_controller',
    'HInfRiccatiSolver', 'RiccatiError', 'RiccatiNoSolutionError', 'RiccatiResult',
    'RiccatiShapeError', 'RiccatiStatus', 'rho_min', 'solve_hinf_are',
]
