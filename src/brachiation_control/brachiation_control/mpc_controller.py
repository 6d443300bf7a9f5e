r"""Nonlinear MPC baseline (``controller_type: mpc``): :class:`MpcController`.

Each tick solves the multiple-shooting problem of :mod:`.mpc_problem` (horizon
``mpc_horizon`` = 0.5 s over ``mpc_intervals`` = 20 intervals, the Lagrangian model of
:mod:`.mpc_model` with the nominal parameters, ``|u| <= torque_limits``) by
``mpc_sqp_iterations`` real-time iterations (1 QP each, qpOASES, warm-started from the last
solution) from the estimate, the angle errors wrapped (the model is 2 pi periodic in the angles,
so the problem is posed at ``x_d + e``) and applies the first input of the solution.

**A failed solve** (the QP solver reports failure or hits its bound of ``nWSR = 10 N``
working-set changes, or the solution is not finite) and **a late one** (its wall time above
``mpc_max_solve_time``, when that is > 0: the answer would come too late to be the command of
this estimate) are reported, never raised: that tick applies the law of the ``lqr`` controller,
``u = u_d - K e_f`` clipped (``K`` the gain of the MPC's terminal cost, ``e_f`` the error with
its angle part limited to ``max_angle_error``; microseconds to evaluate), with
``riccati_ok = False``, ``riccati_reused = True``, ``status = SOLVER_FAILED`` (a late solve:
``NOT_CONVERGED``), ``failures`` counted and the reason in ``message``. After a failure the next
tick starts cold; a late solve keeps its solution as the warm start. Every torque is finite.
``mpc_max_solve_time`` is 0 (off) by default: with it, results depend on the machine's speed.

Output fields (:class:`~brachiation_control.controller_base.ControlOutput`) as the MPC fills
them: ``K`` the LQR gain of the terminal cost, ``P_min_eig`` its ``P``'s smallest eigenvalue,
``V = 1/2 e^T P e``, ``solve_time_us`` the wall time of the tick's SQP iterations,
``nk_iterations`` the QP solver's working-set changes, ``riccati_ok`` the MPC solve succeeded,
``residual`` and ``rho`` NaN. ``use_feedforward``, ``integral_gain`` and ``linearize_at`` do
not apply, nor ``max_angle_error`` except in the fallback (the MPC's input reference is the
setpoint's equilibrium torque; with a reference trajectory, its ``x_d(t), u_d(t)`` held over
the horizon).

CasADi is imported when the first :class:`MpcController` is built (the other controllers do not
load it); the problem is built with the controller (about 1 s, plus about 6 s the first time on
a machine, when the compiled linearisation enters the cache of :mod:`.mpc_codegen`).

Core module: numpy, CasADi (via :mod:`.mpc_problem`) and ``brachiation_model``; no I/O.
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

    shapes_approach = False   # its horizon plans the approach (no approach shaping)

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
        self.problem     # built now (about 1 s; the first time on a machine + 6 s to compile)

    @property
    def problem(self):
        """The :class:`~brachiation_control.mpc_problem.MpcProblem` (built on first use)."""
        if self._problem is None or self._problem_params is not self._params:
            from .mpc_problem import MpcProblem     # CasADi only when an MPC is used
            cfg = self._cfg
            self._problem = MpcProblem(self._params, cfg.mpc_horizon, cfg.mpc_intervals,
                                       cfg.q_diag, cfg.r, cfg.torque_limits,
                                       cfg.mpc_sqp_iterations)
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
        bound = self._cfg.mpc_max_solve_time
        late = solution.ok and bound > 0.0 and solve_time_us > 1e6 * bound
        ok = solution.ok and not late
        if ok:
            u_unc, status, message = solution.u, RiccatiStatus.OK, self._setpoint_warning
        else:
            self._failures += 1
            u_unc = u_target - self._K @ self._feedback_error(e)
            if late:
                status = RiccatiStatus.NOT_CONVERGED
                reason = f'MPC solve late ({solve_time_us:.0f} us > {1e6 * bound:.0f} us)'
            else:
                status = RiccatiStatus.SOLVER_FAILED
                reason = f'MPC solve failed ({solution.status})'
            message = (f'{reason}: LQR fallback at the setpoint'
                       + (f'; {self._setpoint_warning}' if self._setpoint_warning else ''))
        u, sat = self._clip(u_unc)
        with np.errstate(over='ignore', invalid='ignore'):     # V of a wild estimate: inf
            V = 0.5 * float(e @ self._P @ e)
        return ControlOutput(u=u, u_unclipped=u_unc, saturated=sat, K=self._K,
                             P_min_eig=self._min_eig, residual=_nan, riccati_ok=ok,
                             riccati_reused=not ok, failures=self._failures,
                             solve_time_us=solve_time_us, nk_iterations=solution.qp_iterations,
                             rho=_nan, V=V, e=e, message=message,
                             status=status, method=SolveMethod.NONE)
