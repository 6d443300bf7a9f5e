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

import enum
import math
import numbers
from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping, Tuple

import numpy as np

from brachiation_model import RobotParams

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


class LinearizeAt(str, enum.Enum):
    """Input part ``u*`` of the linearization point ``(x_hat, u*)``."""

    LAST_CONTROL = 'last_control'          # paper: the last applied (clipped) control
    SETPOINT_TORQUE = 'setpoint_torque'    # the equilibrium torque of the setpoint


# ------------------------------------------------------------------------------------------
# Configuration
# ------------------------------------------------------------------------------------------
def _real(name: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ControllerConfigError(name, f'must be a real number, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise ControllerConfigError(name, f'must be finite, got {value!r}')
    if positive and value <= 0.0:
        raise ControllerConfigError(name, f'must be > 0, got {value!r}')
    if nonneg and value < 0.0:
        raise ControllerConfigError(name, f'must be >= 0, got {value!r}')
    return value


def _reals(name: str, value: Any, n: int, **kw) -> Tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
        raise ControllerConfigError(name, f'must be a sequence of {n} numbers, got {value!r}')
    items = list(value)
    if len(items) != n:
        raise ControllerConfigError(name, f'must have {n} entries, got {len(items)}')
    return tuple(_real(f'{name}[{i}]', v, **kw) for i, v in enumerate(items))


def _enum(name: str, value: Any, cls):
    try:
        return cls(value)
    except ValueError:
        raise ControllerConfigError(
            name, f'must be one of {[m.value for m in cls]}, got {value!r}') from None


@dataclass(frozen=True)
class ControllerConfig:
    """Validated, immutable controller configuration (SI units).

    Parameters
    ----------
    q_diag : 6 floats
        Diagonal of the state weight ``Q`` (> 0), state order ``[th1, dth1, th2, dth2, th3, dth3]``.
    r : float
        Control weight of eq. (54) (> 0).
    rho : float
        Attenuation level of eq. (54) (> 0); must exceed rho_min over the operating range
        (see ``docs/controller.md``).
    torque_limits : 2 floats
        Symmetric limits ``|T1| <= torque_limits[0]``, ``|T2| <= torque_limits[1]`` [N m]
        (paper: 200, 300).
    use_feedforward : bool
        Add ``u_d = [G1, G2](theta_d)`` (equilibrium torque of the setpoint).  For the PD
        controller: gravity compensation ``[G1, G2](theta)`` at the current angles.
    linearize_at : {'last_control', 'setpoint_torque'}
        Input part ``u*`` of the linearization point (paper: 'last_control').
    controller_type : {'hinf', 'lqr', 'pd'}
    pd_kp : 2 floats
        PD proportional gains on joints 1, 2 [N m / rad] (>= 0).
    pd_kd : 2 floats
        PD derivative gains on joints 1, 2 [N m s / rad] (>= 0).
    rho_raise_factor : float
        On a Riccati failure at ``rho``, retry this tick with ``rho * factor**k`` (> 1).
    rho_max_raises : int
        Number of such retries per tick (>= 0; 0 disables the policy).
    nk_max_iter : int
        Newton-Kleinman iterations before the Schur fallback (>= 1).
    check_stabilizing : bool
        Also require ``A - S P`` Hurwitz when verifying a Riccati solution.
    warm_start : bool
        Use the Newton-Kleinman fast path (False: ordered Schur every tick).
    max_angle_error : float
        Feedback error limit [rad]: when the Euclidean norm of the three joint-angle errors
        exceeds it, the angle part of the error fed to ``-K e`` is scaled down to this norm
        (direction kept; rate errors untouched).  ``inf`` (no limit) reproduces the paper.
        An addition for large setpoint changes; inactive near the setpoint.
    wrap_angles : bool
        Wrap the angle errors to [-π, π) (default True): the model is 2π-periodic in every
        angle, so a passive link that swung once around is back on its setpoint. False takes
        ``x - x_d`` literally, as the paper does.
    integral_gain : 2 floats
        ``K_I`` of the integral action on the actuated angle errors [N m / (rad s)] (H-infinity
        controller only; our addition, ``(0, 0)`` gives the paper's law):
        ``u = u_d - K e - K_I z``, ``z_k+1 = z_k + [e_th1, e_th2] Ts``, integrating only while the
        angle error is inside ``max_angle_error`` and no torque saturates, reset on every new
        setpoint. It removes the static offset ``ΔG / K`` that a plant heavier than the model
        leaves (e.g. +30 % mass: 4.5e-3 rad without, < 1e-4 rad with).
    integral_limit : 2 floats
        Bound on ``|K_I z|`` per joint [N m] (anti-windup).
    control_period : float
        Ts of the integration [s] (the node sets it from its rate).
    model : RobotParams
        Nominal model used by the controller (the plant may differ).

    Raises
    ------
    ControllerConfigError
        Naming the offending field.
    """

    q_diag: Tuple[float, ...] = (3.0e4, 1.0, 1.0e4, 0.3, 100.0, 1.0)
    r: float = 0.01
    rho: float = 30.0
    torque_limits: Tuple[float, float] = (200.0, 300.0)
    use_feedforward: bool = True
    linearize_at: LinearizeAt = LinearizeAt.SETPOINT_TORQUE
    controller_type: ControllerType = ControllerType.HINF
    pd_kp: Tuple[float, float] = (300.0, 150.0)
    pd_kd: Tuple[float, float] = (40.0, 15.0)
    rho_raise_factor: float = 2.0
    rho_max_raises: int = 4
    nk_max_iter: int = 6
    check_stabilizing: bool = True
    warm_start: bool = True
    max_angle_error: float = 0.05
    wrap_angles: bool = True
    integral_gain: Tuple[float, float] = (1500.0, 750.0)
    integral_limit: Tuple[float, float] = (50.0, 50.0)
    control_period: float = 0.001
    model: RobotParams = field(default_factory=RobotParams)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, 'q_diag', _reals('q_diag', self.q_diag, 6, positive=True))
        set_(self, 'r', _real('r', self.r, positive=True))
        set_(self, 'rho', _real('rho', self.rho, positive=True))
        set_(self, 'torque_limits', _reals('torque_limits', self.torque_limits, 2, positive=True))
        for name in ('use_feedforward', 'check_stabilizing', 'warm_start', 'wrap_angles'):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ControllerConfigError(name, f'must be a bool, got {getattr(self, name)!r}')
            set_(self, name, bool(getattr(self, name)))
        set_(self, 'linearize_at', _enum('linearize_at', self.linearize_at, LinearizeAt))
        set_(self, 'controller_type',
             _enum('controller_type', self.controller_type, ControllerType))
        set_(self, 'pd_kp', _reals('pd_kp', self.pd_kp, 2, nonneg=True))
        set_(self, 'pd_kd', _reals('pd_kd', self.pd_kd, 2, nonneg=True))
        factor = _real('rho_raise_factor', self.rho_raise_factor)
        if factor <= 1.0:
            raise ControllerConfigError('rho_raise_factor', f'must be > 1, got {factor!r}')
        set_(self, 'rho_raise_factor', factor)
        for name, lo in (('rho_max_raises', 0), ('nk_max_iter', 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < lo:
                raise ControllerConfigError(name, f'must be an int >= {lo}, got {v!r}')
            set_(self, name, int(v))
        e_max = self.max_angle_error
        if (isinstance(e_max, bool) or not isinstance(e_max, numbers.Real) or math.isnan(e_max)
                or e_max <= 0.0):
            raise ControllerConfigError('max_angle_error',
                                        f'must be > 0 (inf disables), got {e_max!r}')
        set_(self, 'max_angle_error', float(e_max))
        set_(self, 'integral_gain', _reals('integral_gain', self.integral_gain, 2, nonneg=True))
        set_(self, 'integral_limit', _reals('integral_limit', self.integral_limit, 2,
                                            nonneg=True))
        set_(self, 'control_period', _real('control_period', self.control_period, positive=True))
        if not isinstance(self.model, RobotParams):
            raise ControllerConfigError(
                'model', f'must be a RobotParams, got {type(self.model).__name__}')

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
        if not isinstance(mapping, Mapping):
            raise ControllerConfigError('<config>',
                                        f'expected a mapping, got {type(mapping).__name__}')
        known = {f.name for f in fields(cls)}
        kw = {}
        for key, value in mapping.items():
            if key not in known:
                raise ControllerConfigError(key, f'unknown field; expected one of {sorted(known)}')
            kw[key] = value
        if isinstance(kw.get('model'), Mapping):
            try:
                kw['model'] = RobotParams.from_mapping(kw['model'])
            except ValueError as exc:
                raise ControllerConfigError('model', str(exc)) from exc
        return cls(**kw)

    def replace(self, **changes: Any) -> 'ControllerConfig':
        """Copy with some fields changed (validated)."""
        known = {f.name for f in fields(self)}
        for key in changes:
            if key not in known:
                raise ControllerConfigError(key, 'unknown field')
        return replace(self, **changes)
