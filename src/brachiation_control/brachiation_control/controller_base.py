"""The interface shared by the brachiation controllers: :class:`Controller` and its output.

All controllers share one interface (:class:`Controller`)::

    ctrl = make_controller(ControllerConfig())
    ctrl.set_setpoint([th1_d, th2_d, th3_d])      # rad
    out = ctrl.compute(x_hat)                      # x_hat = [th1, dth1, th2, dth2, th3, dth3]
    out.u                                          # [T1, T2] N m, clipped to the torque limits
    ctrl.set_reference(ReferenceTrajectory(...))   # track x_d(t), u_d(t) instead
    out = ctrl.compute(x_hat, t)                   # t: the estimate's stamp [s]

Every controller applies :math:`u = u_d - K(\\hat x - x_d)` (eqs. 53, 62 of the paper for the
H-infinity controller) clipped to the torque limits, with the tracking error
:math:`e = \\hat x - x_d` (eq. 51) and the rest setpoint ``x_d`` of :func:`setpoint_state`.
``compute`` never raises: numerical trouble is reported in the returned :class:`ControlOutput`.

**Setpoint or reference: the latest wins.** :meth:`Controller.set_reference` makes every tick
sample ``x_d(t), u_d(t)`` of a :class:`~brachiation_control.reference.ReferenceTrajectory` at
the estimate's time ``t`` (held at its ends); :meth:`Controller.set_setpoint` drops the
reference; ``set_reference(None)`` returns to the last setpoint. Without a reference a tick does
exactly what it did before references existed (same operations, bit-identical outputs).

**Approach shaping** (``approach_shaping``, on by default; the paper's robot): a new setpoint
that is a passive equilibrium is not fed to the feedback as a step. The first tick after it
plans a rest-to-rest motion of the model from its estimate to the setpoint
(:func:`~brachiation_control.approach.plan_approach`: the passive joint's swing planned away)
and ``x_d(t), u_d(t)`` follow that motion, with its inverse-dynamics feedforward, until it ends
at the setpoint at rest; from then on the tick is the setpoint's (``x_d``, ``u_d`` exactly those
of :meth:`Controller.set_setpoint`). A hand-over's mapped setpoint (the same pose) is not shaped;
a reference ends an approach. Controllers that plan their own approach (the MPC) set
``shapes_approach = False``.

Core module: imports numpy and ``brachiation_model`` only; no I/O.
"""
from __future__ import annotations

import abc
import math
from typing import NamedTuple, Optional, Tuple

import numpy as np

from brachiation_model import equilibrium_torque, wrap_angle
from brachiation_model.hybrid import handover_setpoint, other_gripper, params_holding

from .approach import ApproachError, ApproachLimits, plan_approach
from .controller_config import ControllerConfig, ControllerConfigError, ControllerInputError
from .riccati_types import RiccatiStatus, SolveMethod
from .reference import ReferenceTrajectory
from .setpoint_queue import passive_equilibrium_warning

_isfinite = math.isfinite

__all__ = ['ControlOutput', 'Controller', 'setpoint_state']

_nan = math.nan


# ------------------------------------------------------------------------------------------
# Output
# ------------------------------------------------------------------------------------------
class ControlOutput(NamedTuple):
    """Result of one controller tick.

    An immutable record: a ``NamedTuple``, built every tick, about three times
    cheaper to build than a frozen dataclass.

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
        return any(self.saturated)


def setpoint_state(theta_d) -> np.ndarray:
    """State ``x_d = [th1_d, 0, th2_d, 0, th3_d, 0]`` (any robot: ``[q0_d, 0, q1_d, 0, ...]``)
    of a rest setpoint."""
    th = np.asarray(theta_d, dtype=float)
    x_d = np.zeros(2 * th.shape[0])
    x_d[0::2] = th
    return x_d


# ------------------------------------------------------------------------------------------
# Controllers
# ------------------------------------------------------------------------------------------
class Controller(abc.ABC):
    """Common interface: ``reset()``, ``set_setpoint(theta_d)``, ``compute(x_hat)``."""

    shapes_approach = True
    """Follow a planned approach after a new setpoint when ``approach_shaping`` (module
    docstring); False: a controller that plans its own."""

    def __init__(self, config: ControllerConfig):
        if not isinstance(config, ControllerConfig):
            raise ControllerConfigError(
                '<config>', f'expected ControllerConfig, got {type(config).__name__}')
        self._cfg = config
        self._params = config.model
        self._n = config.model.state_dim    # 2N states
        self._m = config.model.input_dim    # M actuators
        # the paper's sizes (6 states, 2 inputs) keep the scalar code of the hot path
        self._paper_sized = (self._n, self._m) == (6, 2)
        self._umax = np.array(config.torque_limits, dtype=float)
        if self._paper_sized:
            self._umax0, self._umax1 = (float(v) for v in config.torque_limits)
            self._umin0, self._umin1 = -self._umax0, -self._umax1
        self._wrap_angles = config.wrap_angles
        self._x_d: Optional[np.ndarray] = None
        self._u_eq = np.zeros(self._m)  # equilibrium torque of the setpoint [N m]
        self._u_ff = np.zeros(self._m)  # feedforward actually added (u_eq or 0) [N m]
        self._setpoint_warning = ''
        self._setpoint_theta: Optional[np.ndarray] = None   # the last setpoint [rad]
        self._reference: Optional[ReferenceTrajectory] = None
        self._u_ref = np.zeros(self._m)  # u_d(t) of the reference at the last tick [N m]
        self._reference_t: Optional[float] = None   # [s] time of the last reference sample
        self._gripper = 'A'             # the frame of the estimates (see hand_over)
        self._shaping = (config.approach_shaping and self.shapes_approach and self._paper_sized
                         and config.model.robot == 'paper')
        self._approach_limits = ApproachLimits(config.approach_min_time,
                                               config.approach_max_rate)
        self._approach_pending = False
        self._approach: Optional[ReferenceTrajectory] = None   # the approach being followed
        self._approach_t: Optional[float] = None    # [s] time of its last sample
        self._approach_error = ''

    @property
    def config(self) -> ControllerConfig:
        return self._cfg

    @property
    def setpoint(self) -> Optional[np.ndarray]:
        """Setpoint state ``x_d`` (None before :meth:`set_setpoint`); with a reference or while
        an approach is followed (:attr:`approach`), its ``x_d(t)`` at the last tick."""
        return None if self._x_d is None else self._x_d.copy()

    @property
    def reference(self) -> Optional[ReferenceTrajectory]:
        """The reference being tracked (None: the setpoint)."""
        return self._reference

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

    @property
    def approach(self) -> Optional[ReferenceTrajectory]:
        """The approach being followed (module docstring), on the estimates' clock; None: none."""
        return self._approach

    @property
    def approach_error(self) -> str:
        """Why the last approach could not be planned ('' : it was, or none was due)."""
        return self._approach_error

    def set_setpoint(self, theta_d, shaped: bool = True) -> None:
        """Set the joint-angle setpoint ``[th1_d, th2_d, th3_d]`` [rad] (rates 0; another robot:
        one angle per joint, ``N``).

        With ``approach_shaping`` (and ``shaped``) a setpoint that is a passive equilibrium is
        approached along a planned motion from the state of the next tick (module docstring).

        A setpoint with ``th1_d + th3_d != pi/2`` (any robot: a passive joint not at rest) is
        accepted but flagged (:attr:`setpoint_warning`, and in every :class:`ControlOutput`
        message): link 3 cannot be held there at rest, so the error cannot converge to zero.

        Raises
        ------
        ControllerInputError
            Not ``N`` (3) finite numbers.
        """
        joints = self._n // 2
        try:
            th = np.array(theta_d, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ControllerInputError(f'setpoint must be {joints} numbers: {exc}') from None
        if th.shape != (joints,) or not np.all(np.isfinite(th)):
            raise ControllerInputError(
                f'setpoint must be {joints} finite numbers, got {theta_d!r}')
        self._reference = None
        self._setpoint_theta = th
        self._x_d = setpoint_state(th)
        self._u_eq = equilibrium_torque(th, self._params)
        self._u_ff = self._u_eq.copy() if self._cfg.use_feedforward else np.zeros(self._m)
        self._setpoint_warning = passive_equilibrium_warning(th, self._params)
        self._approach = None
        self._approach_pending = shaped and self._shaping and self._setpoint_warning == ''
        self._on_setpoint()

    def _on_setpoint(self) -> None:
        """Hook for subclasses (called after a new setpoint)."""

    @property
    def gripper(self) -> str:
        """The gripper the model hangs from ('A': the paper's frame)."""
        return self._gripper

    def hand_over(self, gripper: str, map_target: bool = True) -> None:
        """The estimates are now in the frame of ``gripper`` ('A' or 'B'): the hand-over.

        The model becomes ``params_holding(gripper, config.model)`` (links 1 and 2 exchanged for
        B: :func:`~brachiation_model.hybrid.params_holding`) and, with ``map_target``, the target
        is held as the same pose in the new frame
        (:func:`~brachiation_model.hybrid.handover_setpoint`; a reference in the old frame
        ends). The same gripper again: nothing changes.
        """
        other_gripper(gripper)              # checks the name
        if gripper == self._gripper:
            return
        self._gripper = gripper
        self._params = params_holding(gripper, self._cfg.model)
        if map_target and self._x_d is not None:
            self.set_setpoint(handover_setpoint(self._x_d[0::2]), shaped=False)

    def set_reference(self, reference: Optional[ReferenceTrajectory]) -> None:
        """Track ``reference`` from now on; ``None``: back to the last setpoint (if any).

        A reference without torques gets its feedforward from the inverse dynamics of this
        controller's model (:meth:`ReferenceTrajectory.with_params`). Until the first tick the
        setpoint is the reference's start.

        Raises
        ------
        ControllerInputError
            ``reference`` is neither a :class:`ReferenceTrajectory` nor None.
        """
        if reference is None:
            if self._reference is not None:
                self._reference = None
                if self._setpoint_theta is not None:
                    self.set_setpoint(self._setpoint_theta)
                else:
                    self._x_d = None
                    self._u_ff = np.zeros(self._m)
            return
        if not isinstance(reference, ReferenceTrajectory):
            raise ControllerInputError(
                f'reference must be a ReferenceTrajectory, got {type(reference).__name__}')
        if reference.torques is None:
            reference = reference.with_params(self._params)
        self._approach = None             # the reference is its own plan
        self._approach_pending = False
        self._reference = reference
        self._setpoint_warning = ''
        self._reference_t = None
        self._follow_reference(reference.start_time)
        self._on_reference()

    def _on_reference(self) -> None:
        """Hook for subclasses (called after a new reference)."""

    def _follow_reference(self, t: Optional[float]) -> None:
        """Set ``x_d``, ``u_d`` to the reference at ``t`` [s].

        Without ``t``: one ``control_period`` after the last sample (the start before any).
        """
        if t is None:
            last = self._reference_t
            t = self._reference.start_time if last is None else last + self._cfg.control_period
        self._reference_t = t
        x_d, u_d = self._reference.sample(t)
        self._x_d = x_d
        self._u_ref = u_d
        self._u_ff = u_d if self._cfg.use_feedforward else np.zeros(self._m)

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget all internal state except configuration and setpoint."""

    @abc.abstractmethod
    def compute(self, x_hat, t: Optional[float] = None) -> ControlOutput:
        """One control tick from the state estimate ``x_hat`` (6,) taken at time ``t`` [s]
        (optional: controllers with memory use it for their time step); never raises."""

    # helpers ----------------------------------------------------------------------------
    def _tracking_error(self, x: np.ndarray) -> np.ndarray:
        """``e = x - x_d``, with the angle errors wrapped to [-π, π) when ``wrap_angles``.

        The model is 2π-periodic in every joint angle (it depends on them only through sin and
        cos), so a link that has swung once around is at the setpoint again; without wrapping,
        the controller would try to unwind the full turn.
        """
        e = x - self._x_d
        if self._wrap_angles and not self._paper_sized:
            e[0::2] = wrap_angle(e[0::2])
        elif self._wrap_angles:
            # Three scalar wraps: the same floating-point operations as the vectorised
            # wrap of e[0::2], without its four temporary arrays.
            e[0] = wrap_angle(float(e[0]))
            e[2] = wrap_angle(float(e[2]))
            e[4] = wrap_angle(float(e[4]))
        return e

    def _feedback_error(self, e: np.ndarray) -> np.ndarray:
        """Error fed to the gain: ``e`` with its angle part limited to ``max_angle_error``."""
        e_max = self._cfg.angle_error_limit
        if e_max == math.inf:
            return e
        if not self._paper_sized:
            angles = e[0::2]
            ea = float(angles @ angles)
            if ea <= e_max * e_max:
                return e
            ef = e.copy()
            ef[0::2] *= e_max / math.sqrt(ea)
            return ef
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
        """``(u, saturated)``: ``u_unc`` clipped to the torque limits, and which joints clipped.

        NaN passes min/max: a NaN law commands no torque on that joint (flagged saturated).
        """
        if not self._paper_sized:
            u = np.minimum(np.maximum(u_unc, -self._umax), self._umax)
            u[np.isnan(u)] = 0.0
            return u, tuple(bool(flag) for flag in (u != u_unc))
        v0, v1 = u_unc.tolist()
        u0 = min(max(v0, self._umin0), self._umax0)
        u1 = min(max(v1, self._umin1), self._umax1)
        if u0 != u0:
            u0 = 0.0
        if u1 != u1:
            u1 = 0.0
        return np.array((u0, u1)), (u0 != v0, u1 != v1)

    def _bad_input_output(self, message: str, failures: int) -> ControlOutput:
        """Safe zero-torque output for a tick that cannot run (no setpoint / bad estimate)."""
        return self._zero_torque_output(message, failures, RiccatiStatus.INVALID_INPUT,
                                        np.full(self._n, _nan))

    def _zero_torque_output(self, message: str, failures: int, status: RiccatiStatus,
                            e: np.ndarray) -> ControlOutput:
        """Zero torque, no gain: the safe output of a tick without a usable control law."""
        z = np.zeros(self._m)
        return ControlOutput(u=z, u_unclipped=z.copy(), saturated=(False,) * self._m, K=None,
                             P_min_eig=_nan, residual=_nan, riccati_ok=False,
                             riccati_reused=False, failures=failures, solve_time_us=0.0,
                             nk_iterations=0, rho=_nan, V=_nan, e=e, message=message,
                             status=status, method=SolveMethod.NONE)

    def _check_tick_input(self, x_hat, t: Optional[float] = None):
        """Return (x, message): x is a (2N,) float array or None when the tick cannot run.

        With a reference, first moves ``x_d``, ``u_d`` to its sample at ``t`` [s].
        """
        if self._reference is not None:
            try:
                self._follow_reference(t)
            except (ArithmeticError, ValueError) as exc:
                return None, f'reference sample at t = {t} failed: {exc}; output zero torque'
        if self._x_d is None:
            return None, 'no setpoint: call set_setpoint() first; output zero torque'
        try:
            x = np.asarray(x_hat, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            return None, 'state estimate is not numeric; output zero torque'
        # Python's isfinite on the six floats: a third of numpy's isfinite(x).all() here.
        if x.shape != (self._n,) or not all(map(_isfinite, x.tolist())):
            return None, f'state estimate must be {self._n} finite numbers; output zero torque'
        if self._approach_pending or self._approach is not None:
            self._follow_approach(x, t)
        return x, ''

    def _follow_approach(self, x: np.ndarray, t: Optional[float]) -> None:
        """Plan the approach from ``x`` on the first tick after a setpoint; set ``x_d``, ``u_d``
        to its sample at ``t`` [s] (without ``t``: one ``control_period`` after the last);
        after its end, the setpoint's own ``x_d``, ``u_d``.

        The plan starts at the angles nearest the setpoint modulo 2π when ``wrap_angles`` (the
        error the feedback sees is wrapped too). A plan that fails leaves the plain step
        (:attr:`approach_error` says why).
        """
        if t is None:
            t = 0.0 if self._approach_t is None else self._approach_t + self._cfg.control_period
        self._approach_t = t
        if self._approach_pending:
            self._approach_pending = False
            start = x.copy()
            if self._wrap_angles:
                start[0::2] = self._setpoint_theta + wrap_angle(x[0::2] - self._setpoint_theta)
            try:
                plan = plan_approach(start, self._setpoint_theta, self._params,
                                     self._approach_limits, self._umax)
            except (ApproachError, ArithmeticError, ValueError) as exc:
                self._approach_error = f'no approach planned: {exc}'
                return
            self._approach_error = ''
            self._approach = plan.shifted(t)
        if t >= self._approach.end_time:
            self._approach = None
            self._x_d = setpoint_state(self._setpoint_theta)
            self._u_ff = self._u_eq.copy() if self._cfg.use_feedforward else np.zeros(self._m)
            return
        x_d, u_d = self._approach.sample(t)
        self._x_d = x_d
        self._u_ff = u_d if self._cfg.use_feedforward else np.zeros(self._m)
