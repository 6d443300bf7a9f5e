"""ROS-free model of the planar 3-link underactuated brachiation robot.

Parameters (:class:`RobotParams`), equations of motion ``M th'' + C + G + F_v = [T1, T2, 0]``,
the state-space form ``x' = f(x) + g(x) u`` with exact Jacobians, equilibria, energy and a shared
RK4 integrator. Imports only numpy; see ``docs/model.md`` for conventions and the derivation.
"""

from .angles import wrap_angle
from .dynamics import (
    ANGLE_INDICES, INPUT_DIM, JOINT_NAMES, RATE_INDICES, STATE_DIM, com_positions, coriolis,
    energy, equilibrium_torque, f_g, friction, gravity, is_passive_equilibrium, kinetic_energy,
    linearize, mass_matrix, passive_joint_residual, potential_energy, validate_input,
    validate_state, x_dot)
from .errors import ModelError, ModelInputError, ModelParameterError
from .integration import integrate, rk4_step
from .params import TORQUE_LIMITS, RobotParams

__all__ = [
    'RobotParams', 'TORQUE_LIMITS',
    'ModelError', 'ModelParameterError', 'ModelInputError',
    'STATE_DIM', 'INPUT_DIM', 'JOINT_NAMES', 'ANGLE_INDICES', 'RATE_INDICES',
    'validate_state', 'validate_input',
    'mass_matrix', 'coriolis', 'gravity', 'friction', 'f_g', 'x_dot', 'linearize',
    'equilibrium_torque', 'passive_joint_residual', 'is_passive_equilibrium',
    'com_positions', 'kinetic_energy', 'potential_energy', 'energy',
    'rk4_step', 'integrate', 'wrap_angle',
]
