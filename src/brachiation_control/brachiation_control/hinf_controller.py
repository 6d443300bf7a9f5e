"""The paper's nonlinear H-infinity controller (Secs. 3-4): re-linearize and re-solve every tick.

Each tick linearizes the robot at ``(x_hat, u*)`` (eqs. 20-22), solves the H-infinity Riccati
equation (eqs. 54/61) with :class:`~brachiation_control.riccati_solver.HInfRiccatiSolver` and
applies

.. math:: u = u_d - K (\\hat x - x_d), \\qquad K = \\frac{1}{r} B^T P

(eqs. 53, 62), with the feedforward ``u_d = [G_1(\\theta_d), G_2(\\theta_d)]`` that holds the
setpoint at rest, clipped to the torque limits.  ``V = e^T P e / 2`` (eq. 56) is reported.

Tracking a reference (:meth:`~brachiation_control.controller_base.Controller.set_reference`):
``x_d = x_d(t)`` and ``u_d = u_d(t)`` at the estimate's stamp ``t``, and the linearization is taken
along the reference, at ``(x_d(t), u_d(t))`` (the time-varying linearization a TVLQR uses, here
with the H-infinity Riccati equation re-solved every tick). Everything else -- warm start, rho
raises, gain reuse, limits, integral action -- is the same.

Core module: imports numpy, scipy and ``brachiation_model`` only; no I/O.
"""
from __future__ import annotations

import math
import time
from typing import Optional

import numpy as np

from brachiation_model import linearize

from .controller_base import Controller, ControlOutput
from .controller_config import ControllerConfig, LinearizeAt
from .riccati_types import RiccatiStatus, SolveMethod
from .riccati_solver import HInfRiccatiSolver

__all__ = ['HInfinityController']

_nan = math.nan

MAX_INTEGRAL_STEPS = 5
"""Longest integral step, in nominal tick periods: a gap in the estimates is not integrated."""
_perf_ns = time.perf_counter_ns


class HInfinityController(Controller):
    """Nonlinear optimal H-infinity controller of the paper (Secs. 3-4).

    Each tick:

    1. linearize :math:`\\dot x = f(x) + g(x) u` at :math:`(\\hat x, u^*)` (eqs. 20-22), with
       ``u*`` the last applied control (``linearize_at='last_control'``, the paper; the setpoint's
       equilibrium torque before the first tick) or the setpoint's equilibrium torque
       (``'setpoint_torque'``); with a reference, at :math:`(x_d(t), u_d(t))` instead;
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
                                         warm_start=cfg.warm_start,
                                         stability_margin=cfg.stability_margin)
        self._use_last = cfg.linearize_at is LinearizeAt.LAST_CONTROL
        self._rhos = tuple(cfg.rho * cfg.rho_raise_factor ** k
                           for k in range(cfg.rho_max_raises + 1))
        self._ki = cfg.integral_gain                  # (M,) N m / (rad s)
        self._integral_max = cfg.integral_limit       # (M,) N m
        self._ts = cfg.control_period                 # s, nominal tick period
        self._e_max_sq = cfg.angle_error_limit ** 2   # rad^2 (inf: no limit)
        self._integrating = any(k > 0.0 for k in cfg.integral_gain)
        # integral action on the actuated joints' angle errors (joints 1, 2: e[0], e[2])
        self._integral_rows = [2 * j for j in cfg.model.actuated_joints]
        self.reset()

    def reset(self) -> None:
        """Forget warm start, last control, last good gain, integral and the failure count."""
        self._solver.reset()
        self._integral = (0.0,) * self._m     # K_I z [N m], joints 1 and 2 (the actuated)
        self._u_last: Optional[np.ndarray] = None
        self._K_good: Optional[np.ndarray] = None
        self._P_good: Optional[np.ndarray] = None
        self._good_info = (_nan, _nan, _nan)  # (min eig, residual, rho) of the last good solution
        self._failures = 0
        self._last_result = None
        self._t_last: Optional[float] = None  # [s] time of the last tick, when given

    @property
    def failures(self) -> int:
        return self._failures

    @property
    def integral_torque(self) -> np.ndarray:
        """The integral action's torque ``K_I z`` on joints 1, 2 (the actuated) [N m]
        (subtracted from u)."""
        return np.array(self._integral)

    @property
    def solver(self) -> HInfRiccatiSolver:
        return self._solver

    @property
    def last_riccati(self):
        """The :class:`~brachiation_control.riccati_solver.RiccatiResult` of the last tick.

        ``None`` before the first tick.
        """
        return self._last_result

    def _on_setpoint(self) -> None:
        """Seed the warm start with the setpoint's own solution if there is none yet.

        This moves the first, cold Schur solve (and LAPACK's first-call overhead, ~1-2 ms) out of
        the first control tick; a failure here is harmless (the tick falls back to Schur).
        """
        self._integral = (0.0,) * self._m     # a new setpoint has its own offset
        if self._solver.P_last is None and self._cfg.warm_start:
            try:
                A, B = linearize(self._x_d, self._u_eq, self._params)
                self._solver.solve(A, B)
            except (ArithmeticError, ValueError):
                pass

    def _on_reference(self) -> None:
        """A new reference has its own offset: restart the integral action."""
        self._integral = (0.0,) * self._m

    def _linearization_input(self) -> np.ndarray:
        if self._use_last and self._u_last is not None:
            return self._u_last
        return self._u_eq

    def compute(self, x_hat, t: Optional[float] = None) -> ControlOutput:
        """One tick: linearize, solve the Riccati equation, apply the gain (never raises).

        ``t`` [s] is the time of the estimate (its stamp): the integral action then steps by the
        actual time since the last tick, bounded to ``[0, MAX_INTEGRAL_STEPS * control_period]``
        (``control_period`` without ``t``, or on the first tick).
        """
        x, msg = self._check_tick_input(x_hat, t)
        if x is None:
            return self._bad_input_output(msg, self._failures)
        ts = self._ts
        if t is not None:
            if self._t_last is not None:
                ts = min(max(t - self._t_last, 0.0), MAX_INTEGRAL_STEPS * self._ts)
            self._t_last = t
        try:
            return self._tick(x, ts)
        except Exception as exc:  # noqa: BLE001 - safety net: the tick must not raise
            self._failures += 1
            self._u_last = np.zeros(self._m)
            message = f'internal error {type(exc).__name__}: {exc}; zero torque'
            return self._bad_input_output(message, self._failures)

    def _tick(self, x: np.ndarray, ts: float) -> ControlOutput:
        msg = ''
        t0 = _perf_ns()
        try:
            if self._reference is None:
                A, B = linearize(x, self._linearization_input(), self._params)
            else:
                A, B = linearize(self._x_d, self._u_ref, self._params)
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
            P, K = res.P, res.K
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
            u_unc = np.zeros(self._m)
            u, sat = u_unc.copy(), (False,) * self._m
            V = _nan
            min_eig = residual = rho = _nan
        else:
            u_unc = self._u_ff - K @ self._feedback_error(e)
            if self._integrating and not self._paper_sized:
                u_unc = u_unc - np.array(self._integral)
            elif self._integrating:
                z0, z1 = self._integral
                v0, v1 = u_unc.tolist()
                u_unc = np.array((v0 - z0, v1 - z1))
            u, sat = self._clip(u_unc)
            V = 0.5 * float(e @ P @ e)
            if self._integrating:
                self._integrate(e, sat, ts)
        self._u_last = u
        if self._setpoint_warning:
            msg = f'{msg}; {self._setpoint_warning}' if msg else self._setpoint_warning
        return ControlOutput(u=u, u_unclipped=u_unc, saturated=sat, K=K, P_min_eig=min_eig,
                             residual=residual, riccati_ok=ok, riccati_reused=reused,
                             failures=self._failures, solve_time_us=solve_us, nk_iterations=iters,
                             rho=rho, V=V, e=e, message=msg, status=status, method=method)


    def _integrate(self, e: np.ndarray, saturated, ts: float) -> None:
        """``K_I z += K_I [e_th1, e_th2] ts`` near the setpoint and unsaturated; clamp.

        Frozen (anti-windup) while any torque saturates or the angle error is outside
        ``max_angle_error``; the sum is clamped to ``|K_I z| <= integral_limit`` per joint.
        """
        if not self._paper_sized:
            if any(saturated):
                return
            angles = e[0::2]
            if float(angles @ angles) > self._e_max_sq:
                return
            z = np.array(self._integral) + np.array(self._ki) * e[self._integral_rows] * ts
            limit = np.array(self._integral_max)
            self._integral = tuple(np.minimum(np.maximum(z, -limit), limit).tolist())
            return
        if saturated[0] or saturated[1]:
            return
        e0, e2, e4 = float(e[0]), float(e[2]), float(e[4])
        if e0 * e0 + e2 * e2 + e4 * e4 > self._e_max_sq:
            return
        (k0, k1), (m0, m1) = self._ki, self._integral_max
        z0, z1 = self._integral
        self._integral = (min(max(z0 + k0 * e0 * ts, -m0), m0),
                          min(max(z1 + k1 * e2 * ts, -m1), m1))
