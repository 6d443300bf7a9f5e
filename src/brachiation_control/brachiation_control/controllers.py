"""Controllers of the 3-link brachiation robot: the paper's nonlinear H-infinity and baselines.

All controllers share one interface (:class:`Controller`)::

    ctrl = make_controller(ControllerConfig())
    ctrl.set_setpoint([th1_d, th2_d, th3_d])      # rad
    out = ctrl.compute(x_hat)                      # x_hat = [th1, dth1, th2, dth2, th3, dth3]
    out.u                                          # [T1, T2] N m, clipped to the torque limits

:class:`HInfinityController` (paper, Secs. 3-4) re-linearizes every tick at ``(x_hat, u*)``
(eqs. 20-22), solves the H-infinity Riccati equation (eq. 54) for ``P`` and applies

.. math:: u = u_d - K (\\hat x - x_d), \\qquad K = \\frac{1}{r} B^T P

(eqs. 53, 62) with the feedforward ``u_d = [G_1(\\theta_d), G_2(\\theta_d)]`` that holds the
setpoint at rest.  :class:`LqrController` (fixed gain, linearized once at the setpoint) and
:class:`PdGravityController` (PD on the actuated joints + gravity compensation) are baselines.

``compute`` never raises: numerical trouble is reported in the returned :class:`ControlOutput`
(see the failure policy in :class:`HInfinityController`).  The only exceptions of this module
are :class:`ControllerConfigError` (bad configuration) and :class:`ControllerInputError`
(bad setpoint), raised outside the tick.

Core module: imports numpy, scipy and ``brachiation_model`` only; no I/O.
"""
from __future__ import annotations

import abc
import enum
import math
import numbers
import time
from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping, Optional, Sequence, Tuple

import numpy as np
import scipy.linalg as sla

from brachiation_model import (RobotParams, equilibrium_torque, gravity, linearize,
                               passive_joint_residual)

from .riccati import HInfRiccatiSolver, RiccatiStatus, SolveMethod

__all__ = [
    'ControllerConfigError',
    'ControllerInputError',
    'ControllerType',
    'LinearizeAt',
    'ControllerConfig',
    'ControlOutput',
    'Controller',
    'HInfinityController',
    'LqrController',
    'PdGravityController',
    'make_controller',
    'chatter_fraction',
    'setpoint_state',
]

_ANGLES = (0, 2, 4)           # indices of the joint angles in the state vector
_nan = math.nan
_perf_ns = time.perf_counter_ns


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


# ------------------------------------------------------------------------------------------
# Output
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class ControlOutput:
    """Result of one controller tick.

    Attributes
    ----------
    u : ndarray (2,)
        Applied torques ``[T1, T2]`` [N m] (clipped).
    u_unclipped : ndarray (2,)
        Torques before clipping [N m].
    saturated : tuple of 2 bool
        Per-joint saturation flags.
    K : ndarray (2, 6) or None
        Gain used this tick (``u = u_d - K e``).
    P_min_eig : float
        Smallest eigenvalue of the Riccati solution used (``nan`` if none).
    residual : float
        Relative Riccati residual of the solution used.
    riccati_ok : bool
        The Riccati equation was solved and verified this tick (possibly at a raised rho).
    riccati_reused : bool
        The gain is the last good one from an earlier tick (this tick's solve failed).
    failures : int
        Cumulative number of ticks whose Riccati solve failed at every rho tried.
    solve_time_us : float
        Wall time of linearization + Riccati + gain [us].
    nk_iterations : int
        Newton-Kleinman iterations this tick.
    rho : float
        Attenuation level of the solution used.
    V : float
        Lyapunov function ``0.5 e^T P e`` (eq. 56).
    e : ndarray (6,)
        Tracking error ``x_hat - x_d``.
    message : str
        Empty when nominal; otherwise what happened (failure reason, rho raised, ...).
    status : RiccatiStatus
        Status of this tick's (last) Riccati attempt.
    method : SolveMethod
        Riccati algorithm that produced the accepted solution this tick.
    """

    u: np.ndarray
    u_unclipped: np.ndarray
    saturated: Tuple[bool, bool]
    K: Optional[np.ndarray]
    P_min_eig: float
    residual: float
    riccati_ok: bool
    riccati_reused: bool
    failures: int
    solve_time_us: float
    nk_iterations: int
    rho: float
    V: float
    e: np.ndarray
    message: str = ''
    status: RiccatiStatus = RiccatiStatus.OK
    method: SolveMethod = SolveMethod.NONE

    @property
    def any_saturated(self) -> bool:
        return self.saturated[0] or self.saturated[1]


def setpoint_state(theta_d) -> np.ndarray:
    """State ``x_d = [th1_d, 0, th2_d, 0, th3_d, 0]`` of a rest setpoint."""
    th = np.asarray(theta_d, dtype=float)
    return np.array((th[0], 0.0, th[1], 0.0, th[2], 0.0))


def chatter_fraction(u, torque_limits: Sequence[float] = (200.0, 300.0),
                     threshold: float = 0.1) -> float:
    """Fraction of ticks where some torque jumps by more than ``threshold`` of its range.

    ``range_i = 2 * torque_limits[i]``; a tick ``k >= 1`` chatters when
    ``max_i |u[k, i] - u[k-1, i]| / range_i > threshold``.  The fraction is over the
    ``N - 1`` consecutive pairs.

    Parameters
    ----------
    u : (N, m) array_like
        Torque history [N m].
    torque_limits : m floats
        Symmetric limits [N m].
    threshold : float
        Jump size as a fraction of the range (default 10 %).

    Returns
    -------
    float
        In [0, 1]; 0 for fewer than 2 samples.
    """
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[0] < 2:
        return 0.0
    rng = 2.0 * np.asarray(torque_limits, dtype=float)
    jumps = np.abs(np.diff(u, axis=0)) > threshold * rng
    return float(np.count_nonzero(jumps.any(axis=1))) / (u.shape[0] - 1)


# ------------------------------------------------------------------------------------------
# Controllers
# ------------------------------------------------------------------------------------------
class Controller(abc.ABC):
    """Common interface: ``reset()``, ``set_setpoint(theta_d)``, ``compute(x_hat)``."""

    def __init__(self, config: ControllerConfig):
        if not isinstance(config, ControllerConfig):
            raise ControllerConfigError(
                '<config>', f'expected ControllerConfig, got {type(config).__name__}')
        self._cfg = config
        self._params = config.model
        self._umax = np.array(config.torque_limits)
        self._umin = -self._umax
        self._x_d: Optional[np.ndarray] = None
        self._u_eq = np.zeros(2)        # equilibrium torque of the setpoint [N m]
        self._u_ff = np.zeros(2)        # feedforward actually added (u_eq or 0) [N m]
        self._setpoint_warning = ''

    @property
    def config(self) -> ControllerConfig:
        return self._cfg

    @property
    def setpoint(self) -> Optional[np.ndarray]:
        """Setpoint state ``x_d`` (None before :meth:`set_setpoint`)."""
        return None if self._x_d is None else self._x_d.copy()

    @property
    def u_d(self) -> np.ndarray:
        """Feedforward torque added to the feedback [N m] (zeros when disabled)."""
        return self._u_ff.copy()

    @property
    def setpoint_is_passive_equilibrium(self) -> bool:
        return self._setpoint_warning == ''

    @property
    def setpoint_warning(self) -> str:
        """Non-empty when the setpoint cannot be held at rest (passive joint not in equilibrium)."""
        return self._setpoint_warning

    def set_setpoint(self, theta_d) -> None:
        """Set the joint-angle setpoint ``[th1_d, th2_d, th3_d]`` [rad] (rates 0).

        A setpoint with ``th1_d + th3_d != pi/2`` is accepted but flagged
        (:attr:`setpoint_warning`, and in every :class:`ControlOutput` message): link 3 cannot
        be held there at rest, so the error cannot converge to zero.

        Raises
        ------
        ControllerInputError
            Not three finite numbers.
        """
        try:
            th = np.array(theta_d, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ControllerInputError(f'setpoint must be 3 numbers: {exc}') from None
        if th.shape != (3,) or not np.all(np.isfinite(th)):
            raise ControllerInputError(f'setpoint must be 3 finite numbers, got {theta_d!r}')
        self._x_d = setpoint_state(th)
        self._u_eq = equilibrium_torque(th, self._params)
        self._u_ff = self._u_eq.copy() if self._cfg.use_feedforward else np.zeros(2)
        g3 = passive_joint_residual(th, self._params)
        tol = 1e-6 * max(1.0, abs(self._params.m3 * self._params.g * self._params.l3))
        self._setpoint_warning = '' if abs(g3) <= tol else \
            f'setpoint is not a passive equilibrium (G3 = {g3:.3g} N m; need th1 + th3 = pi/2)'
        self._on_setpoint()

    def _on_setpoint(self) -> None:
        """Hook for subclasses (called after a new setpoint)."""

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget all internal state except configuration and setpoint."""

    @abc.abstractmethod
    def compute(self, x_hat) -> ControlOutput:
        """One control tick from the state estimate ``x_hat`` (6,); never raises."""

    # helpers ----------------------------------------------------------------------------
    def _tracking_error(self, x: np.ndarray) -> np.ndarray:
        """``e = x - x_d``, with the angle errors wrapped to [-π, π) when ``wrap_angles``.

        The model is 2π-periodic in every joint angle (it depends on them only through sin and
        cos), so a link that has swung once around is at the setpoint again; without wrapping,
        the controller would try to unwind the full turn.
        """
        e = x - self._x_d
        if self._cfg.wrap_angles:
            e[0::2] = (e[0::2] + math.pi) % (2.0 * math.pi) - math.pi
        return e

    def _feedback_error(self, e: np.ndarray) -> np.ndarray:
        """Error fed to the gain: ``e`` with its angle part limited to ``max_angle_error``."""
        e_max = self._cfg.max_angle_error
        if e_max == math.inf:
            return e
        ea = e[0] * e[0] + e[2] * e[2] + e[4] * e[4]
        if ea <= e_max * e_max:
            return e
        ef = e.copy()
        s = e_max / math.sqrt(ea)
        ef[0] *= s
        ef[2] *= s
        ef[4] *= s
        return ef

    def _clip(self, u_unc: np.ndarray):
        u = np.minimum(np.maximum(u_unc, self._umin), self._umax)
        sat = (bool(u[0] != u_unc[0]), bool(u[1] != u_unc[1]))
        return u, sat

    def _bad_input_output(self, message: str, failures: int) -> ControlOutput:
        """Safe zero-torque output for a tick that cannot run (no setpoint / bad estimate)."""
        z = np.zeros(2)
        return ControlOutput(z, z.copy(), (False, False), None, _nan, _nan, False, False, failures,
                             0.0, 0, _nan, _nan, np.full(6, _nan), message,
                             RiccatiStatus.INVALID_INPUT, SolveMethod.NONE)

    def _check_tick_input(self, x_hat):
        """Return (x, message): x is a (6,) float array or None when the tick cannot run."""
        if self._x_d is None:
            return None, 'no setpoint: call set_setpoint() first; output zero torque'
        try:
            x = np.asarray(x_hat, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            return None, 'state estimate is not numeric; output zero torque'
        if x.shape != (6,) or not np.isfinite(x).all():
            return None, 'state estimate must be 6 finite numbers; output zero torque'
        return x, ''


class HInfinityController(Controller):
    """Nonlinear optimal H-infinity controller of the paper (Secs. 3-4).

    Each tick:

    1. linearize :math:`\\dot x = f(x) + g(x) u` at :math:`(\\hat x, u^*)` (eqs. 20-22), with
       ``u*`` the last applied control (``linearize_at='last_control'``, the paper; the setpoint's
       equilibrium torque before the first tick) or the setpoint's equilibrium torque
       (``'setpoint_torque'``);
    2. solve :math:`A^T P + P A + Q - P(\\frac{2}{r} B B^T - \\frac{1}{\\rho^2} I) P = 0` (eq. 54):
       Newton-Kleinman warm-started from the previous tick, ordered Schur as fallback, every
       solution verified (symmetric, positive definite, relative residual <= 1e-8,
       ``A - (1/r) B B^T P`` and ``A - S P`` Hurwitz);
    3. :math:`K = \\frac{1}{r} B^T P`, :math:`u = u_d - K(\\hat x - x_d)`, clipped to the limits.

    Failure policy (the tick never raises):

    * Riccati failure at the configured ``rho`` -> retry the same tick at
      ``rho * rho_raise_factor**k``, ``k = 1..rho_max_raises`` (reported in ``rho`` and
      ``message``; the next tick starts again from the configured ``rho``);
    * still failing -> reuse the last good gain ``K`` (``riccati_reused=True``; ``failures``
      counts these ticks);
    * no good gain ever (first tick fails) -> zero torque (the hanging robot comes to rest under
      gravity and friction) with ``riccati_ok=False``;
    * invalid state estimate (shape / non-finite) or no setpoint -> zero torque.
    """

    def __init__(self, config: ControllerConfig):
        super().__init__(config)
        cfg = config
        self._solver = HInfRiccatiSolver(cfg.Q, cfg.r, cfg.rho, nk_max_iter=cfg.nk_max_iter,
                                         check_stabilizing=cfg.check_stabilizing,
                                         warm_start=cfg.warm_start)
        self._inv_r = 1.0 / cfg.r
        self._use_last = cfg.linearize_at is LinearizeAt.LAST_CONTROL
        self._rhos = tuple(cfg.rho * cfg.rho_raise_factor ** k
                           for k in range(cfg.rho_max_raises + 1))
        self._ki = np.array(cfg.integral_gain)
        self._integral_max = np.array(cfg.integral_limit)
        self._integrating = bool(np.any(self._ki > 0.0))
        self.reset()

    def reset(self) -> None:
        """Forget warm start, last control, last good gain, integral and the failure count."""
        self._solver.reset()
        self._integral_torque = np.zeros(2)   # K_I z [N m]
        self._u_last: Optional[np.ndarray] = None
        self._K_good: Optional[np.ndarray] = None
        self._P_good: Optional[np.ndarray] = None
        self._good_info = (_nan, _nan, _nan)  # (min eig, residual, rho) of the last good solution
        self._failures = 0
        self._last_result = None

    @property
    def failures(self) -> int:
        return self._failures

    @property
    def integral_torque(self) -> np.ndarray:
        """The integral action's torque ``K_I z`` on joints 1, 2 [N m] (subtracted from u)."""
        return self._integral_torque.copy()

    @property
    def solver(self) -> HInfRiccatiSolver:
        return self._solver

    @property
    def last_riccati(self):
        """The :class:`~brachiation_control.riccati.RiccatiResult` of the last tick (or None)."""
        return self._last_result

    def _on_setpoint(self) -> None:
        """Seed the warm start with the setpoint's own solution if there is none yet.

        This moves the first, cold Schur solve (and LAPACK's first-call overhead, ~1-2 ms) out of
        the first control tick; a failure here is harmless (the tick falls back to Schur).
        """
        self._integral_torque = np.zeros(2)   # a new setpoint has its own offset
        if self._solver.P_last is None and self._cfg.warm_start:
            try:
                A, B = linearize(self._x_d, self._u_eq, self._params)
                self._solver.solve(A, B)
            except (ArithmeticError, ValueError):
                pass

    def _linearization_input(self) -> np.ndarray:
        if self._use_last and self._u_last is not None:
            return self._u_last
        return self._u_eq

    def compute(self, x_hat) -> ControlOutput:
        """One tick: linearize, solve the Riccati equation, apply the gain (never raises)."""
        x, msg = self._check_tick_input(x_hat)
        if x is None:
            return self._bad_input_output(msg, self._failures)
        try:
            return self._tick(x)
        except Exception as exc:  # noqa: BLE001 - safety net: the tick must not raise
            self._failures += 1
            self._u_last = np.zeros(2)
            message = f'internal error {type(exc).__name__}: {exc}; zero torque'
            return self._bad_input_output(message, self._failures)

    def _tick(self, x: np.ndarray) -> ControlOutput:
        msg = ''
        t0 = _perf_ns()
        try:
            A, B = linearize(x, self._linearization_input(), self._params)
        except (ArithmeticError, ValueError) as exc:   # singular M etc.: a failed solve
            A = B = None
            lin_error = f'linearization failed: {exc}'
        else:
            lin_error = ''
        res = None
        iters = 0
        if A is not None:
            for k, rho in enumerate(self._rhos):
                # retries at a raised rho go straight to Schur (the warm start is for rho[0])
                res = self._solver.solve(A, B, rho=rho, fast=(k == 0))
                iters += res.iterations
                if res.ok:
                    break
        reused = False
        self._last_result = res
        if res is not None and res.ok:
            P = res.P
            K = (B.T @ P) * self._inv_r
            K.setflags(write=False)
            self._K_good, self._P_good = K, P
            self._good_info = (res.min_eig, res.residual, res.rho)
            min_eig, residual, rho = self._good_info
            status, method, ok = res.status, res.method, True
            if res.rho != self._cfg.rho:
                msg = f'rho raised to {res.rho:g} this tick ({self._cfg.rho:g} failed)'
        else:
            self._failures += 1
            status = res.status if res is not None else RiccatiStatus.INVALID_INPUT
            reason = lin_error or (res.reason if res is not None else '')
            method, ok = SolveMethod.NONE, False
            if self._K_good is not None:
                K, P = self._K_good, self._P_good
                min_eig, residual, rho = self._good_info
                reused = True
                msg = f'Riccati failed ({status.value}: {reason}); reusing last good gain'
            else:
                K = P = None
                msg = f'Riccati failed ({status.value}: {reason}); no good gain yet, zero torque'
        solve_us = (_perf_ns() - t0) * 1e-3
        e = self._tracking_error(x)
        if K is None:
            u_unc = np.zeros(2)
            u, sat = u_unc.copy(), (False, False)
            V = _nan
            min_eig = residual = rho = _nan
        else:
            u_unc = self._u_ff - K @ self._feedback_error(e) - self._integral_torque
            u, sat = self._clip(u_unc)
            V = 0.5 * float(e @ P @ e)
            if self._integrating:
                self._integrate(e, sat)
        self._u_last = u
        if self._setpoint_warning:
            msg = f'{msg}; {self._setpoint_warning}' if msg else self._setpoint_warning
        return ControlOutput(u, u_unc, sat, K, min_eig, residual, ok, reused, self._failures,
                             solve_us, iters, rho, V, e, msg, status, method)


    def _integrate(self, e: np.ndarray, saturated) -> None:
        """``K_I z += K_I [e_th1, e_th2] Ts`` near the setpoint and unsaturated; clamp."""
        e_max = self._cfg.max_angle_error
        if saturated[0] or saturated[1] or e[0] * e[0] + e[2] * e[2] + e[4] * e[4] > e_max * e_max:
            return
        step = self._ki * np.array((e[0], e[2])) * self._cfg.control_period
        self._integral_torque = np.clip(self._integral_torque + step, -self._integral_max,
                                        self._integral_max)


class LqrController(Controller):
    """Fixed-gain LQR linearized once at the setpoint ``(x_d, u_eq)``.

    Solves :math:`A^T P + P A + Q - \\frac{1}{r} P B B^T P = 0` (standard LQR with ``R = r I``,
    i.e. the ``rho -> inf`` limit of the paper's form with the 2/r replaced by the 1/r that makes
    ``K = (1/r) B^T P`` the optimal gain) at each new setpoint and applies
    ``u = u_d - K (x_hat - x_d)``, clipped.  If the setpoint linearization is not stabilizable
    the controller outputs zero torque and says so in ``message``.
    """

    def __init__(self, config: ControllerConfig):
        super().__init__(config)
        self._K: Optional[np.ndarray] = None
        self._P: Optional[np.ndarray] = None
        self._error = 'no setpoint'

    def reset(self) -> None:
        """Nothing to forget beyond the gain, which depends only on the setpoint."""

    def _on_setpoint(self) -> None:
        cfg = self._cfg
        A, B = linearize(self._x_d, self._u_eq, self._params)
        try:
            P = sla.solve_continuous_are(A, B, cfg.Q, cfg.r * np.eye(2))
        except (np.linalg.LinAlgError, ValueError) as exc:
            self._K = self._P = None
            self._error = f'LQR Riccati failed at this setpoint: {exc}'
            return
        P = 0.5 * (P + P.T)
        self._P = P
        self._K = (B.T @ P) / cfg.r
        self._K.setflags(write=False)
        self._min_eig = float(np.linalg.eigvalsh(P)[0])
        self._error = ''

    def compute(self, x_hat) -> ControlOutput:
        x, msg = self._check_tick_input(x_hat)
        if x is None:
            return self._bad_input_output(msg, 0)
        e = self._tracking_error(x)
        if self._K is None:
            z = np.zeros(2)
            return ControlOutput(z, z.copy(), (False, False), None, _nan, _nan, False, False, 1,
                                 0.0, 0, _nan, _nan, e, self._error, RiccatiStatus.SOLVER_FAILED,
                                 SolveMethod.NONE)
        u_unc = self._u_ff - self._K @ self._feedback_error(e)
        u, sat = self._clip(u_unc)
        return ControlOutput(u, u_unc, sat, self._K, self._min_eig, 0.0, True, False, 0, 0.0, 0,
                             math.inf, 0.5 * float(e @ self._P @ e), e, self._setpoint_warning,
                             RiccatiStatus.OK, SolveMethod.SCHUR)


class PdGravityController(Controller):
    """PD on the actuated joints plus gravity compensation (baseline).

    .. math::

        T_i = [G_i(\\theta)] - k_{p,i} (\\theta_i - \\theta_{i,d}) - k_{d,i} \\dot\\theta_i,
        \\qquad i = 1, 2,

    where the bracketed gravity term is present when ``use_feedforward`` is True.  The passive
    joint is not controlled (it settles only through its own friction and the coupling).
    """

    def __init__(self, config: ControllerConfig):
        super().__init__(config)
        self._kp = np.array(config.pd_kp)
        self._kd = np.array(config.pd_kd)
        K = np.zeros((2, 6))
        K[0, 0], K[0, 1] = self._kp[0], self._kd[0]
        K[1, 2], K[1, 3] = self._kp[1], self._kd[1]
        K.setflags(write=False)
        self._Kpd = K

    def reset(self) -> None:
        """Stateless."""

    def compute(self, x_hat) -> ControlOutput:
        x, msg = self._check_tick_input(x_hat)
        if x is None:
            return self._bad_input_output(msg, 0)
        e = self._tracking_error(x)
        u_unc = -(self._Kpd @ self._feedback_error(e))
        if self._cfg.use_feedforward:
            u_unc = u_unc + gravity((x[0], x[2], x[4]), self._params)[:2]
        u, sat = self._clip(u_unc)
        return ControlOutput(u, u_unc, sat, self._Kpd, _nan, _nan, True, False, 0, 0.0, 0, _nan,
                             _nan, e, self._setpoint_warning, RiccatiStatus.OK, SolveMethod.NONE)


def make_controller(config: ControllerConfig) -> Controller:
    """Instantiate the controller selected by ``config.controller_type``."""
    cls = {ControllerType.HINF: HInfinityController,
           ControllerType.LQR: LqrController,
           ControllerType.PD: PdGravityController}[config.controller_type]
    return cls(config)
