"""Configuration of the brachiation controllers: :class:`ControllerConfig` and its enums.

The weights ``Q = diag(q_diag)``, ``r`` and the attenuation level ``rho`` are those of the
paper's Riccati equation (eqs. 54/61); ``torque_limits`` are the actuator limits of Sec. 6
(200 and 300 N m).  The remaining fields select the controller and our additions to the paper's
law (error limit, angle wrapping, integral action, rho-raise failure policy).

The errors of the controller package live here too: :class:`ControllerConfigError` (bad
configuration, naming the field) and :class:`ControllerInputError` (bad setpoint).

Core module: imports numpy and ``brachiation_model`` only; no I/O.
"""
from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional, Tuple

import numpy as np

from brachiation_model import RobotParams
from brachiation_model.declaration import (check_known_keys, checked_replace,
                                           config_from_mapping, declared, given_field, is_given,
                                           validate_declared)
from brachiation_model.params import PAPER
from brachiation_model.sampling import declared_period

__all__ = [
    'ControllerConfigError',
    'ControllerInputError',
    'ControllerType',
    'LinearizeAt',
    'ControllerConfig',
]


class ControllerConfigError(ValueError):
    """A :class:`ControllerConfig` field is invalid; ``.field`` names it."""

    def __init__(self, field_name: str, message: str):
        super().__init__(f'{field_name}: {message}')
        self.field = field_name


class ControllerInputError(ValueError):
    """A setpoint passed to :meth:`Controller.set_setpoint` is malformed (shape / non-finite)."""


class ControllerType(str, enum.Enum):
    HINF = 'hinf'     # paper's nonlinear H-infinity controller
    LQR = 'lqr'       # fixed LQR gain, linearized once at the setpoint
    PD = 'pd'         # PD on the actuated joints + gravity compensation
    MPC = 'mpc'       # nonlinear MPC (CasADi, multiple shooting, real-time iteration)


class LinearizeAt(str, enum.Enum):
    """Input part ``u*`` of the linearization point ``(x_hat, u*)``."""

    LAST_CONTROL = 'last_control'          # paper: the last applied (clipped) control
    SETPOINT_TORQUE = 'setpoint_torque'    # the equilibrium torque of the setpoint


# ------------------------------------------------------------------------------------------
# Configuration
# ------------------------------------------------------------------------------------------
def _fail(name: str, reason: str) -> ControllerConfigError:
    return ControllerConfigError(name, reason)


def _apply_robot_defaults(config: 'ControllerConfig') -> bool:
    """Replace the fields not given explicitly by the robot's tuning.

    The tuning is the ``controller:`` section of the robot's description
    (``config/robots/<robot>.yaml``): the paper's gains (for 200 / 300 N m actuators and a 2.5 kg
    robot) are the default of every field, so a field not given takes the robot's value; a value
    given explicitly is kept, even one equal to the paper's default (``config.given``:
    :func:`~brachiation_model.declaration.is_given`). Returns whether anything changed.
    """
    from brachiation_model.robots import cached_robot
    tuning = cached_robot(config.model.robot).tuning.get('controller', {})
    check_known_keys(tuning, [f.name for f in dataclasses.fields(config)
                              if f.name not in ('model', 'given')], _fail, where='controller: ')
    changed = False
    for field in dataclasses.fields(config):
        if field.name in tuning and not is_given(config, field.name, field.default):
            object.__setattr__(config, field.name, tuning[field.name])
            changed = True
    return changed


@dataclass(frozen=True)
class ControllerConfig:
    """Validated, immutable controller configuration (SI units).

    Each field's declaration (``declared(...)``: description, unit, range, default) is the one
    place the setting is described; the controller node's ROS parameters, ``config/controller.yaml``
    and ``docs/parameters.md`` are derived from it. Notes beyond the one-line descriptions:

    - ``rho`` must exceed rho_min over the operating range (``docs/controller.md``).
    - ``use_feedforward``: ``u_d = [G1, G2](theta_d)``, the equilibrium torque of the setpoint;
      for the PD controller, gravity compensation ``[G1, G2](theta)`` at the current angles.
    - ``max_angle_error``: when the Euclidean norm of the three joint-angle errors exceeds it, the
      angle part of the error fed to ``-K e`` is scaled down to this norm (direction kept; rate
      errors untouched); ``0`` (no limit) reproduces the paper. Inactive near the setpoint.
    - ``integral_gain``: ``u = u_d - K e - K_I z``, ``z_k+1 = z_k + [e_th1, e_th2] Ts_k`` with
      ``Ts_k`` the time since the last tick (the estimates' stamps; see ``control_period``),
      integrating only while the angle error is inside ``max_angle_error`` and no torque
      saturates, reset on every new setpoint. It removes the static offset ``ΔG / K`` that a
      plant heavier than the model leaves (+30 % mass: 4.5e-3 rad without, < 1e-4 rad with).
    - ``stability_margin``: the Riccati equation is solved for ``A + alpha I`` (a prescribed
      degree of stability): a mode that ``Q`` cannot speed up, such as RicMonk's barely
      controllable hook swing, is made to decay at rate ``alpha`` (docs/multidof.md).
    - ``approach_shaping``: on a new setpoint (not a hand-over's mapped one) that is a passive
      equilibrium of the paper's robot, the first tick plans
      :func:`~brachiation_control.approach.plan_approach` from its estimate, and ``x_d(t), u_d(t)``
      follow it until it ends at the setpoint at rest (``docs/controller.md``, "Approach").
    - The torque limits are the model's (``model.torque_limits``, :attr:`torque_limits`).

    Raises
    ------
    ControllerConfigError
        Naming the offending field.
    """

    controller_type: ControllerType = declared(
        ControllerType.HINF, description="'hinf' (the paper), 'lqr' (fixed gain at the setpoint), "
        "'pd' (PD + gravity) or 'mpc' (nonlinear MPC baseline)",
        choices=[m.value for m in ControllerType])
    q_diag: Tuple[float, ...] = declared(
        (3.0e4, 1.0, 1.0e4, 0.3, 100.0, 1.0), description='diagonal of the state weight Q of eq. '
        '54, state order [th1, th1_dot, th2, th2_dot, th3, th3_dot] (2N entries: [q0, dq0, '
        'q1, dq1, ...] for another robot)', length=0, low=0.0,
        exclusive_low=True)
    r: float = declared(0.01, description='control weight r of the Riccati equation (eq. 54)',
                        low=1e-9, high=1e9)
    rho: float = declared(30.0, description='attenuation level rho of eq. 54', low=1e-6,
                          high=1e9)
    use_feedforward: bool = declared(True, description='add u_d, the torque that holds the '
                                     'setpoint at rest')
    linearize_at: LinearizeAt = declared(
        LinearizeAt.SETPOINT_TORQUE, description="u* of the linearization (x_hat, u*): "
        "'last_control' (paper) or 'setpoint_torque'", choices=[m.value for m in LinearizeAt])
    pd_kp: Tuple[float, float] = declared((300.0, 150.0), description='PD controller: Kp of '
                                          'joints 1, 2 (one per actuator)', unit='N*m/rad', length=0, low=0.0)
    pd_kd: Tuple[float, float] = declared((40.0, 15.0), description='PD controller: Kd of '
                                          'joints 1, 2 (one per actuator)', unit='N*m*s/rad', length=0,
                                          low=0.0)
    rho_raise_factor: float = declared(2.0, description='failed solve: retry this tick with rho '
                                       '* factor^k', low=1.0, exclusive_low=True, high=1e3)
    rho_max_raises: int = declared(4, description='retries per tick (0: no retry)', low=0,
                                   high=50)
    nk_max_iter: int = declared(6, description='Newton-Kleinman iterations before the Schur '
                                'fallback', low=1, high=100)
    warm_start: bool = declared(True, description='Newton-Kleinman fast path warm-started from '
                                'the last P (false: Schur every tick)')
    stability_margin: float = declared(
        0.0, description='alpha of the shifted Riccati equation (A + alpha I): every '
        'closed-loop mode of the linearization decays at least as exp(-alpha t); 0: the paper',
        unit='1/s', low=0.0, high=100.0)
    check_stabilizing: bool = declared(True, description='also require A - S P Hurwitz (the '
                                       'stabilizing ARE solution) when verifying P')
    max_angle_error: float = declared(0.05, description='feedback sees the angle error scaled to '
                                      'at most this norm; 0: no limit (the paper)', unit='rad',
                                      low=0.0, high=100.0)
    approach_shaping: bool = declared(
        True, description='a new setpoint is approached along a planned rest-to-rest motion of '
        'the model from the current state (the passive joint\'s swing planned away, '
        'brachiation_control.approach) tracked with its inverse-dynamics feedforward; false: '
        'the step goes straight to the feedback')
    approach_min_time: float = declared(1.0, description='shortest approach', unit='s',
                                        low=0.05, high=60.0)
    approach_max_rate: float = declared(1.5, description='largest planned rate of an actuated '
                                        'joint on an approach (sets its duration, 1.875 D / '
                                        'rate for a distance D)', unit='rad/s', low=1e-3,
                                        high=100.0)
    integral_gain: Tuple[float, float] = declared(
        (1500.0, 750.0), description='integral action on the errors of joints 1, 2 (one per '
        'actuator; our addition; [0, 0]: the paper)', unit='N*m/(rad*s)', length=0, low=0.0)
    integral_limit: Tuple[float, float] = declared(
        (50.0, 50.0), description='anti-windup bound on the integral torque of joints 1, 2 '
        '(one per actuator)', unit='N*m', length=0, low=0.0)
    mpc_horizon: float = declared(0.5, description='MPC: prediction horizon', unit='s',
                                  low=1e-3, high=10.0)
    mpc_intervals: int = declared(20, description='MPC: multiple-shooting intervals over the '
                                  'horizon (one RK4 step each)', low=2, high=200)
    mpc_sqp_iterations: int = declared(1, description='MPC: SQP iterations (one QP each) per '
                                       'tick; 1: real-time iteration', low=1, high=50)
    mpc_max_solve_time: float = declared(0.0, description='MPC: a tick whose solve takes '
                                         'longer (wall time) is a late solve: LQR fallback, '
                                         'reported; 0: no bound', unit='s', low=0.0, high=10.0)
    wrap_angles: bool = declared(True, description='wrap angle errors to [-pi, pi) (false: x - '
                                 'x_d literally, as the paper)')
    control_period: float = declared_period("the integral action steps by the time between "
                                            "the estimates' stamps, this on the first tick, at "
                                            'most 5x this after a gap (the node sets it to '
                                            '1/rate)', parameter=False)
    model: RobotParams = declared(default_factory=RobotParams, description='nominal model (the '
                                  'plant may differ)', ros_name='model')
    given: Optional[frozenset] = given_field()   # the fields set explicitly (None: not known)

    def __post_init__(self) -> None:
        validate_declared(self, _fail)      # coerced to the annotations, checked against ranges
        if self.model.robot != PAPER and _apply_robot_defaults(self):
            validate_declared(self, _fail)
        n, m = self.model.state_dim, self.model.input_dim
        for name, size in (('q_diag', n), ('pd_kp', m), ('pd_kd', m), ('integral_gain', m),
                           ('integral_limit', m)):
            if len(getattr(self, name)) != size:
                raise _fail(name, f'must have {size} entries for robot {self.model.robot!r} '
                            f'({n} states, {m} actuators), got {len(getattr(self, name))}')

    @property
    def torque_limits(self) -> Tuple[float, ...]:
        """Actuator limits ``|T1|, |T2|`` (one per actuator) [N m]: the model's."""
        return self.model.torque_limits

    @property
    def angle_error_limit(self) -> float:
        """``max_angle_error`` as a number to compare with [rad] (``inf`` for "no limit", 0)."""
        return self.max_angle_error if self.max_angle_error > 0.0 else math.inf

    @property
    def Q(self) -> np.ndarray:
        """State weight matrix ``diag(q_diag)``."""
        return np.diag(self.q_diag)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> 'ControllerConfig':
        """Build from a flat mapping (YAML / ROS parameters); ``model`` may be a mapping.

        Raises
        ------
        ControllerConfigError
            Unknown key or invalid value (the message names it).
        """
        return config_from_mapping(cls, mapping, _fail)

    def replace(self, **changes: Any) -> 'ControllerConfig':
        """Copy with some fields changed (validated)."""
        return checked_replace(self, changes, _fail)
