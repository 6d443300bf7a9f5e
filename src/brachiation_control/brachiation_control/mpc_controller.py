r"""Nonlinear MPC baseline (``controller_type: mpc``): :class:`MpcController`.

Each tick solves the multiple-shooting problem of :mod:`.mpc_problem` (horizon
``mpc_horizon`` = 0.5 s over ``mpc_intervals`` = 20 intervals, the Lagrangian model of
:mod:`.mpc_model` with the nominal parameters, ``|u| <= torque_limits``) by
``mpc_sqp_iterations`` real-time iterations (1 QP each, qpOASES, warm-started from the last
solution) from the estimate, the angle errors wrapped (the model is 2 pi periodic in the angles,
so the problem is posed at ``x_d + e``) and applies the first input of the solution.

**A failed solve** (the QP solver reports failure, hits ``nWSR`` or ``mpc_max_solve_time``, or
returns a non-finite solution) is reported, never raised: that tick applies the LQR law at the
setpoint, ``u = u_d - K e`` clipped (the gain of the MPC's terminal cost), with
``riccati_ok = False``, ``riccati_reused = True``, ``status = SOLVER_FAILED``, ``failures``
counted and the reason in ``message``; the next tick starts cold. Every torque is finite.

Output fields (:class:`~brachiation_control.controller_base.ControlOutput`) as the MPC fills
them: ``K`` the LQR gain of the terminal cost, ``P_min_eig`` its ``P``'s smallest eigenvalue,
``V = 1/2 e^T P e``, ``solve_time_us`` the wall time of the tick's SQP iterations,
``nk_iterations`` the QP solver's working-set changes, ``riccati_ok`` the MPC solve succeeded,
``residual`` and ``rho`` NaN. ``use_feedforward``, ``max_angle_error``, ``integral_gain`` and
``linearize_at`` do not apply (the MPC's input reference is the setpoint's equilibrium torque;
with a reference trajectory, its ``x_d(t), u_d(t)`` held over the horizon).

CasADi is imported when the first :class:`MpcController` is built (the other controllers do not
load it). Core module: numpy, CasADi (via :mod:`.mpc_problem`) and ``brachiation_model``; no I/O.
"""
from __future__ import annotations

import math
import time
from typing import Optional

import numpy as np

from .baselines import setpoint_lqr
from .controller_base import Controller, ControlOutput
from .controller_config import ControllerConfig, ControllerConfigError
from .riccati_types import RiccatiStatus, SolveMethod

__all__ = ['MpcController']

_nan = math.nan


class MpcController(Controller):
    """Nonlinear MPC by real-time iteration, LQR fallback on a failed solve (module docstring).

    Raises
    ------
    ControllerConfigError
        The model is not the paper's 3-link robot (``model``).
    """

    def __init__(self, config: ControllerConfig):
        super().__init__(config)
        if not self._paper_sized or config.model.robot != 'paper':
            raise ControllerConfigError('model', 'the MPC baseline models the paper\'s 3-link '
                                        f'robot only, got robot {config.model.robot!r}')
        self._problem = None
        self._problem_params = None
        self._K: Optional[np.ndarray] = None
        self._P: Optional[np.ndarray] = None
        self._min_eig = _nan
        self._error = 'no setpoint'
        self._failures = 0
        self._last_t: Optional[float] = None

    @property
    def problem(self):
        """The :class:`~brachiation_control.mpc_problem.MpcProblem` (built on first use)."""
        if self._problem is None or self._problem_params is not self._params:
            from .mpc_problem import MpcProblem     # CasADi only when an MPC is used
            cfg = self._cfg
            self._problem = MpcProblem(self._params, cfg.mpc_horizon, cfg.mpc_intervals,
                                       cfg.q_diag, cfg.r, cfg.torque_limits,
                                       cfg.mpc_sqp_iterations, cfg.mpc_max_solve_time)
            self._problem_params = self._params
            if self._P is not None:
                self._problem.set_terminal_cost(self._P)
        return self._problem

    def reset(self) -> None:
        """Forget the warm start and the tick time (the next solve starts cold)."""
        if self._problem is not None:
            self._problem.reset()
        self._last_t = None

    def _on_setpoint(self) -> None:
        self._update_terminal_cost(self._u_eq)

    def _on_reference(self) -> None:
        self._update_terminal_cost(self._u_ref)

    def _update_terminal_cost(self, u_target: np.ndarray) -> None:
        K, P = setpoint_lqr(self._x_d, u_target, self._params, self._cfg)
        if K is None:
            self._K = self._P = None
            self._error = P
            return
        self._K, self._P = K, P
        self._min_eig = float(np.linalg.eigvalsh(P)[0])
        self._error = ''
        self.problem.set_terminal_cost(P)

    def _u_target(self) -> np.ndarray:
        """The input reference: the setpoint's equilibrium torque, or the reference's u_d."""
        return self._u_ref if self._reference is not None else self._u_eq

    def compute(self, x_hat, t: Optional[float] = None) -> ControlOutput:
        x, msg = self._check_tick_input(x_hat, t)
        if x is None:
            return self._bad_input_output(msg, self._failures)
        e = self._tracking_error(x)
        if self._K is None:
            return self._zero_torque_output(self._error, self._failures,
                                            RiccatiStatus.SOLVER_FAILED, e)
        elapsed = self._cfg.control_period
        if t is not None and self._last_t is not None and t > self._last_t:
            elapsed = t - self._last_t
        self._last_t = t
        u_target = self._u_target()
        problem = self.problem
        start = time.perf_counter()
        solution = problem.solve(self._x_d + e, self._x_d, u_target, elapsed)
        solve_time_us = 1e6 * (time.perf_counter() - start)
        if solution.ok:
            u_unc, status, message = solution.u, RiccatiStatus.OK, self._setpoint_warning
        else:
            self._failures += 1
            u_unc = u_target - self._K @ e
            status = RiccatiStatus.SOLVER_FAILED
            message = (f'MPC solve failed ({solution.status}): LQR fallback at the setpoint'
                       + (f'; {self._setpoint_warning}' if self._setpoint_warning else ''))
        u, sat = self._clip(u_unc)
        return ControlOutput(u=u, u_unclipped=u_unc, saturated=sat, K=self._K,
                             P_min_eig=self._min_eig, residual=_nan, riccati_ok=solution.ok,
                             riccati_reused=not solution.ok, failures=self._failures,
                             solve_time_us=solve_time_us, nk_iterations=solution.qp_iterations,
                             rho=_nan, V=0.5 * float(e @ self._P @ e), e=e, message=message,
                             status=status, method=SolveMethod.NONE)
