"""Validated, immutable configuration of the H-infinity Kalman filter.

:class:`FilterConfig` is the only way tuning enters :class:`~.hinf_filter.HInfinityKalmanFilter`:
a node (or a test, or a YAML scenario) builds one, every field is checked once here, and the
filter core never re-validates on its hot path. Every validation failure raises
:class:`FilterConfigError` whose message starts with the offending field name and which carries
that name in :attr:`FilterConfigError.field`.

Matrices may be given as a scalar (``s I``), a 1-D diagonal or a full square matrix; they are
stored as read-only ``float64`` ndarrays of full shape.

Units (state ``x = [th1, dth1, th2, dth2, th3, dth3]`` in rad and rad/s, ``y = [th1, th2, th3]``
in rad):

- ``Q``: *continuous-time* process-noise intensity ``E[w(t) w(s)^T] = Q delta(t - s)``; rows of
  angles in rad^2/s, rows of rates in (rad/s)^2/s = rad^2/s^3. The filter discretizes it per step
  (``Q_d = dt (I + A dt/2) Q (I + A dt/2)^T``), so the tuning does not depend on the sample period.
- ``R``: discrete measurement-noise covariance of one sample, rad^2.
- ``P0``: covariance of the initial estimate ``x0``, rad^2 and (rad/s)^2.
- ``W``, ``theta``: the H-infinity weight and level; ``theta W`` is subtracted from the
  information matrix ``P^-1``, so ``theta W`` has units of ``P^-1`` (1/rad^2, s^2/rad^2).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping, Optional, Tuple

import numpy as np

from brachiation_model import ANGLE_INDICES, RobotParams
from brachiation_model.params import PAPER
from brachiation_model.declaration import (check_declared, checked_replace, coerce_declared,
                                           config_from_mapping, declared, given_field, is_given)

__all__ = [
    'FilterConfig',
    'FilterConfigError',
    'N_STATES',
    'N_INPUTS',
    'N_DISTURBANCES',
    'N_PARAMETERS',
    'PHI_METHODS',
    'DEFAULT_X0',
    'full_matrix',
    'check_definite',
    'tuning_matrix',
    'MISMATCH_TUNING',
]

N_STATES = 6   # [th1, dth1, th2, dth2, th3, dth3]
N_INPUTS = 2   # [T1, T2] in N m (joint 3 is passive)
N_DISTURBANCES = 3   # [d1, d2, d3] generalized torque disturbances in N m, one per joint
N_PARAMETERS = 6     # relative errors of [m1, m2, m3, I1, I2, I3]
PHI_METHODS = ('taylor2', 'expm')

#: Default initial estimate: the robot hanging straight down at rest (rad, rad/s).
DEFAULT_X0 = (math.pi / 2.0, 0.0, 0.0, 0.0, 0.0, 0.0)

# ---------------------------------------------------------------------------- default tuning
# Chosen for Ts = 1 ms and angle-only measurements (encoder-grade noise sigma ~ 1e-3 rad); the
# reasoning and the measured performance are in docs/estimator.md.
_SIGMA_ANGLE = 1.0e-3            # rad, assumed angle-measurement noise standard deviation
_DEFAULT_R = (_SIGMA_ANGLE ** 2,) * 3                 # rad^2
_Q_ANGLE = 1.0e-8                # rad^2/s: angles integrate the rates (kinematics exact)
_Q_RATE = 1.0                    # rad^2/s^3: unmodelled joint accelerations (friction, inertia)
_DEFAULT_Q = (_Q_ANGLE, _Q_RATE) * 3
_DEFAULT_P0 = (1.0e-2, 2.0e-2) * 3  # rad^2, (rad/s)^2: 0.1 rad, 0.14 rad/s (starts near rest)
_DEFAULT_W = (0.0, 1.0, 0.0, 1.0, 0.0, 1.0)           # weight the rates (what we estimate)
_DEFAULT_THETA = 10.0            # s^2/rad^2 with W above: ~1/3 of the steady-state limit (~31)
_DEFAULT_MARGIN = 0.1            # existence condition checked at theta / (1 - margin)
_DEFAULT_DISTURBANCE_P0 = (1.0e2,) * 3   # N^2 m^2: 10 N m, the size of a 30 % mass error

#: The filter for angle noise and a wrong model (docs/estimator.md, "A model that is wrong"):
#: low process noise on the rates, R = 10 sigma^2, the Kalman filter, and the six mass /
#: inertia error states (12 states). Not the default: it fails two cases of the fault catalogue
#: (an estimate off by 3 rad, a 20 ms measurement delay) that the default survives.
MISMATCH_TUNING = {'Q': (_Q_ANGLE, 1.0e-2) * 3, 'R': (1.0e-5,) * 3, 'theta': 0.0,
                   'parameter_Q': 1.0e-3}



def _size_defaults(config: 'FilterConfig') -> None:
    """Size the paper's defaults for another robot (``2N`` states, ``N`` joint angles measured).

    The defaults are per joint: ``W``, ``Q``, ``P0`` repeat their (angle, rate) pair, ``R`` its
    angle variance, per joint; ``measured_indices`` are the angles; ``x0`` is the robot hanging
    at rest (:meth:`~brachiation_model.robots.RobotDescription.rest_angles`). A value given
    explicitly is kept (and must have the robot's size).
    """
    from brachiation_model.robots import cached_robot
    joints = config.params.state_dim // 2
    sized = {'W': _DEFAULT_W[:2] * joints, 'Q': _DEFAULT_Q[:2] * joints,
             'P0': _DEFAULT_P0[:2] * joints, 'R': _DEFAULT_R[:1] * joints,
             'measured_indices': tuple(config.params.angle_indices)}
    for name, default in (('W', _DEFAULT_W), ('Q', _DEFAULT_Q), ('P0', _DEFAULT_P0),
                          ('R', _DEFAULT_R), ('measured_indices', tuple(ANGLE_INDICES))):
        if not is_given(config, name, tuple(default)):
            object.__setattr__(config, name, sized[name])
    if not is_given(config, 'x0', tuple(DEFAULT_X0)):
        rest = np.zeros(2 * joints)
        rest[0::2] = cached_robot(config.params.robot).rest_angles()
        object.__setattr__(config, 'x0', tuple(rest.tolist()))


class FilterConfigError(ValueError):
    """An invalid filter configuration value.

    Attributes
    ----------
    field : str
        Name of the offending :class:`FilterConfig` field (also the start of the message).
    """

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f'{field}: {message}')
        self.field = field


def full_matrix(field: str, value: Any, n: int) -> np.ndarray:
    """Return ``value`` (scalar, length-``n`` diagonal or ``n x n``) as a full float matrix.

    Raises
    ------
    FilterConfigError
        Naming ``field``, if the value is not numeric, has the wrong shape, is non-finite or is
        not symmetric.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise FilterConfigError(field, f'must be numeric, got {value!r}') from error
    if arr.ndim == 0:
        arr = float(arr) * np.eye(n)
    elif arr.ndim == 1:
        if arr.shape != (n,):
            raise FilterConfigError(
                field, f'diagonal must have {n} entries, got shape {arr.shape}')
        arr = np.diag(arr)
    elif arr.shape != (n, n):
        raise FilterConfigError(
            field, f'must be a scalar, a {n}-vector (diagonal) or a {n}x{n} matrix, '
                   f'got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise FilterConfigError(field, 'must be finite (no NaN or inf)')
    scale = max(1.0, float(np.max(np.abs(arr))))
    if np.max(np.abs(arr - arr.T)) > 1e-12 * scale:
        raise FilterConfigError(field, 'must be symmetric')
    return 0.5 * (arr + arr.T)


def check_definite(field: str, arr: np.ndarray, strict: bool) -> None:
    """Raise unless ``arr`` is positive definite (``strict``) or positive semidefinite."""
    eig = np.linalg.eigvalsh(arr)
    tol = 1e-12 * max(1.0, float(np.max(np.abs(eig))))
    if strict and eig[0] <= 0.0:
        raise FilterConfigError(
            field, f'must be positive definite, smallest eigenvalue is {eig[0]:.3g}')
    if not strict and eig[0] < -tol:
        raise FilterConfigError(
            field, f'must be positive semidefinite, smallest eigenvalue is {eig[0]:.3g}')


def tuning_matrix(field: str, value: Any, n: int, strict: bool) -> np.ndarray:
    """:func:`full_matrix` checked by :func:`check_definite`: a tuning matrix ``Q, R, W, P0``."""
    arr = full_matrix(field, value, n)
    check_definite(field, arr, strict)
    return arr


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(arr, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclasses.dataclass(frozen=True, eq=False)
class FilterConfig:
    """Tuning and model of the H-infinity Kalman filter (Simon 2006, ch. 11; paper eqs. 74-75).

    Parameters
    ----------
    theta : float
        H-infinity performance level ``theta >= 0`` [1/(units of W)]. ``theta = 0`` is the
        (extended) Kalman filter. Default 10 s^2/rad^2, about a third of the value (~31) above
        which the steady-state recursion at setpoint 1 has no solution.
    W : scalar, (6,) diagonal or (6, 6)
        Symmetric positive semidefinite weight of the estimation error in the H-infinity cost.
        Default ``diag(0, 1, 0, 1, 0, 1)``: the rates, which are what the filter reconstructs.
    Q : scalar, (6,) or (6, 6)
        Continuous-time process-noise intensity, symmetric PSD (rad^2/s, rad^2/s^3).
        Default ``diag(1e-8, 1, 1e-8, 1, 1e-8, 1)``.
    R : scalar, (m,) or (m, m)
        Measurement-noise covariance, symmetric positive definite (rad^2). Default ``1e-6 I3``.
    P0 : scalar, (6,) or (6, 6)
        Initial covariance, symmetric positive definite. Default ``diag(1e-2, 2e-2, ...)``
        (0.1 rad, 0.14 rad/s standard deviations), small enough that the default ``theta``
        needs no fallback during the start-up transient. Note that the existence condition needs
        ``theta < (1 - existence_margin) / P0_rate`` at the first step, else the first steps
        fall back to ``theta = 0``.
    x0 : (6,)
        Initial state estimate (rad, rad/s). Default hanging straight down at rest,
        ``[pi/2, 0, 0, 0, 0, 0]``. Also the state a divergence resets to.
    params : RobotParams
        The filter's own (nominal) model parameters; the plant may differ. Default nominal.
    measured_indices : tuple of int
        State indices that are measured, ``C = I6[measured_indices, :]``. Default (0, 2, 4).
    phi_method : {'taylor2', 'expm'}
        Discretization of the Jacobian: ``I + A dt + (A dt)^2 / 2`` (default; relative error vs
        expm median 7e-8, max 1.3e-6 at 1 kHz along a closed-loop run, see docs/estimator.md)
        or :func:`scipy.linalg.expm`.
    substeps : int
        RK4 substeps per prediction of the state (>= 1). Default 1.
    existence_margin : float
        ``0 <= margin < 1``. The existence condition is checked at ``theta / (1 - margin)``
        instead of ``theta``, which bounds the posterior covariance by ``P_KF / margin`` (the
        Kalman posterior divided by the margin). Default 0.1; 0 is the bare condition.
    disturbance_Q : scalar, (3,) or (3, 3)
        Random-walk intensity :math:`Q_d` of the generalized torque disturbances ``d`` on the
        three joints (N^2 m^2/s), symmetric PSD. Zero (default): no disturbance state, the
        filter's state is ``x``. Otherwise the filter estimates ``[x; d]`` with
        ``M(theta) theta'' + C + G + F_v = S u + d``, ``d' = w_d``, ``E[w_d w_d^T] = Q_d delta``
        (:mod:`.disturbance_model`): a disturbance observer inside the filter that takes up what
        the nominal model gets wrong (a mass, an inertia, an unknown constant torque), so that
        the rates stay unbiased and a low ``Q`` on the rates can filter angle noise.
    disturbance_P0 : scalar, (3,) or (3, 3)
        Initial covariance of ``d`` (N^2 m^2), symmetric positive definite (``d`` starts at 0).
        Default ``1e2 I3`` (10 N m). Only used with a non-zero ``disturbance_Q``.
    parameter_Q : float
        Random-walk intensity (1/s) of the relative errors ``p`` of the model's six masses and
        inertias ``(m1, m2, m3, I1, I2, I3)``, estimated with the state (the filter's model is
        ``theta_j = theta_j,nominal (1 + p_j)``, :mod:`.disturbance_model`); 0 (default): none.
    parameter_P0 : float
        Initial variance of each ``p_j`` (``p`` starts at 0). Default 0.25 (50 %).

    Raises
    ------
    FilterConfigError
        For any invalid field; the message and ``.field`` name it.
    """

    theta: float = declared(_DEFAULT_THETA, description='H-infinity level theta (0: the Kalman '
                            'filter)', unit='1/(units of W) (s^2/rad^2 with the default W)',
                            low=0.0, high=1e9)
    W: Any = declared(_DEFAULT_W, description='diagonal of the error weight W (6; 2N)')
    Q: Any = declared(_DEFAULT_Q, description='diagonal of the continuous process-noise intensity '
                      'Q (6; 2N)', unit='rad^2/s, rad^2/s^3')
    R: Any = declared(_DEFAULT_R, description='diagonal of the angle-noise covariance R (3; N)',
                      unit='rad^2')
    P0: Any = declared(_DEFAULT_P0, description='diagonal of the initial covariance (6; 2N)',
                       unit='rad^2, (rad/s)^2')
    x0: Any = declared(DEFAULT_X0, description='initial estimate (see '
                       'init_from_first_measurement; another robot: default hanging at rest)',
                       unit='rad, rad/s')
    params: RobotParams = declared(default_factory=RobotParams, description="the filter's "
                                   'nominal model', ros_name='model')
    measured_indices: Tuple[int, ...] = declared(tuple(ANGLE_INDICES), description='measured '
                                                 'state indices', parameter=False)
    phi_method: str = declared('taylor2', description='discretization of the Jacobian',
                               choices=PHI_METHODS)
    substeps: int = declared(1, description='RK4 substeps of the prediction', low=1, high=1000)
    existence_margin: float = declared(_DEFAULT_MARGIN, description='margin of the existence '
                                       'condition check', low=0.0, high=0.999)
    disturbance_Q: Any = declared((0.0,) * N_DISTURBANCES, description='diagonal of the '
                                  'random-walk intensity of the joint torque disturbances d (3), '
                                  'estimated with the state; 0: no disturbance state',
                                  unit='N^2 m^2/s')
    disturbance_P0: Any = declared(_DEFAULT_DISTURBANCE_P0, description='diagonal of the initial '
                                   'covariance of the torque disturbances (3)', unit='N^2 m^2')
    parameter_Q: float = declared(0.0, description='random-walk intensity of the relative errors '
                                  'of the six masses and inertias, estimated with the state; '
                                  '0: none', unit='1/s', low=0.0, high=1e6)
    parameter_P0: float = declared(0.25, description='initial variance of each relative mass '
                                   'or inertia error', low=0.0, exclusive_low=True, high=1e6)
    given: Optional[frozenset] = given_field()   # the fields set explicitly (None: not known)

    def __post_init__(self) -> None:
        """Validate every field and store matrices as read-only full ``float64`` arrays."""
        set_ = object.__setattr__
        coerce_declared(self, FilterConfigError)     # theta, substeps, params, measured_indices...
        n = self.params.state_dim
        if self.params.robot != PAPER:
            _size_defaults(self)
        idx = self.measured_indices
        if not idx or len(set(idx)) != len(idx) or min(idx) < 0 or max(idx) >= n:
            raise FilterConfigError(
                'measured_indices', f'must be distinct state indices in [0, {n}), got {idx!r}')
        m = len(idx)

        for name, size, strict in (('W', n, False), ('Q', n, False),
                                   ('R', m, True), ('P0', n, True),
                                   ('disturbance_Q', N_DISTURBANCES, False),
                                   ('disturbance_P0', N_DISTURBANCES, True)):
            set_(self, name, _frozen(tuning_matrix(name, getattr(self, name), size, strict)))

        try:
            x0 = np.array(self.x0, dtype=float)
        except (TypeError, ValueError) as error:
            raise FilterConfigError('x0', f'must be numeric, got {self.x0!r}') from error
        if x0.shape != (n,):
            raise FilterConfigError('x0', f'must have shape ({n},), got {x0.shape}')
        if not np.all(np.isfinite(x0)):
            raise FilterConfigError('x0', 'must be finite')
        set_(self, 'x0', _frozen(x0))
        check_declared(self, FilterConfigError)   # the declared ranges of the scalars

    # ---------------------------------------------------------------------------- helpers
    @property
    def disturbance_states(self) -> int:
        """Disturbance states in the filter: 3 with a non-zero ``disturbance_Q``, else 0."""
        return N_DISTURBANCES if np.any(self.disturbance_Q) else 0

    @property
    def parameter_states(self) -> int:
        """Mass and inertia error states in the filter: 6 with ``parameter_Q > 0``, else 0."""
        return N_PARAMETERS if self.parameter_Q > 0.0 else 0

    @property
    def C(self) -> np.ndarray:
        """Measurement matrix ``C = I6[measured_indices, :]`` (``I_2N``; a new array)."""
        return np.eye(self.params.state_dim)[list(self.measured_indices), :]

    @classmethod
    def paper(cls, **fields: Any) -> 'FilterConfig':
        """The paper's H-infinity filter on the robot's 6 states (``theta = 10``, ``Q_rate = 1``,
        ``R = 1e-6``, no mass / inertia error states; today the default, named for the tests
        and studies that must stay on it), with ``fields`` changed.

        Raises
        ------
        FilterConfigError
            For an unknown field name or an invalid value.
        """
        return cls(**{'Q': _DEFAULT_Q, 'R': _DEFAULT_R, 'theta': _DEFAULT_THETA,
                      'parameter_Q': 0.0, **fields})

    @classmethod
    def mismatch(cls, **fields: Any) -> 'FilterConfig':
        """The filter for angle noise and a wrong model, :data:`MISMATCH_TUNING` (12 states),
        with ``fields`` changed.

        Raises
        ------
        FilterConfigError
            For an unknown field name or an invalid value.
        """
        return cls(**{**MISMATCH_TUNING, **fields})

    @classmethod
    def field_names(cls) -> tuple:
        """Names of all configuration fields, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> 'FilterConfig':
        """Build a configuration from a mapping (YAML section, ROS parameters).

        Missing keys take their defaults. ``params`` may be a :class:`RobotParams` or a mapping
        of its fields.

        Raises
        ------
        FilterConfigError
            For an unknown key (named in the message) or any invalid value.
        """
        return config_from_mapping(cls, mapping, FilterConfigError)

    def replace(self, **fields: Any) -> 'FilterConfig':
        """Return a validated copy with some fields changed.

        Raises
        ------
        FilterConfigError
            For an unknown field name or an invalid value.
        """
        return checked_replace(self, fields, FilterConfigError)
