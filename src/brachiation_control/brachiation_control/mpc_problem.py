r"""The MPC's optimal-control problem and its real-time-iteration solver (CasADi + qpOASES).

Multiple shooting over ``N`` intervals of ``h = T / N`` (default ``T = 0.5 s``, ``N = 20``:
the horizon of the ICRA 2025 AI Olympics winner), states ``x_0 .. x_N`` and inputs
``u_0 .. u_{N-1}`` (166 variables at N = 20):

.. math::

    \min_w \; \sum_{k=0}^{N-1} h\left[(x_k - x_d)^T Q (x_k - x_d) + r |u_k - u_d|^2\right]
           + (x_N - x_d)^T P (x_N - x_d)

    \text{s.t.}\quad x_0 = \hat x, \qquad x_{k+1} = \Phi(x_k, u_k), \qquad |u_k| \le u_{max},

with ``Q = diag(q_diag)`` and ``r`` the controller's weights (those of the H-infinity and LQR
controllers), ``P`` the LQR solution at the setpoint (the infinite-horizon cost to go of the
continuous-time cost ``integral e^T Q e + r |u - u_d|^2 dt`` near the setpoint, so the stage
cost is that integral by the rectangle rule), and ``Phi`` one RK4 step of ``h`` of the
Lagrangian model (:mod:`.mpc_model`).

**Real-time iteration** (Diehl et al. 2005), bounded SQP: each iteration linearises the
shooting constraints at the current guess ``(x_bar, u_bar)`` (exact Jacobians by CasADi's AD,
compiled to C by :mod:`.mpc_codegen`),

.. math:: \delta x_{k+1} = A_k \delta x_k + B_k \delta u_k + c_k, \qquad
          c_k = \Phi(\bar x_k, \bar u_k) - \bar x_{k+1}, \qquad \delta x_0 = 0,

keeps the cost exact (it is quadratic: Gauss-Newton is its exact Hessian), condenses the
states out (``delta X = Gamma delta U + phi``, the full-condensing of acados'
``FULL_CONDENSING_QPOASES``) and solves the dense QP in the ``2 N`` input steps

.. math:: \min_{\delta U} \tfrac12 \delta U^T H_c \delta U + g_c^T \delta U
          \quad\text{s.t.}\quad -u_{max} - \bar U \le \delta U \le u_{max} - \bar U

with qpOASES (active set, at most ``nWSR`` working-set changes), unless the unconstrained
minimiser (one Cholesky solve, ``-H_c^{-1} g_c``) lies within the bounds: it is then the QP's
solution (the QP is convex; so it is whenever the optimal inputs stay off the torque limits,
e.g. near the setpoint), at a fraction of a qpOASES call's cost. ``iterations`` such QPs per
tick (1: the RTI scheme). The step is the full Newton step of the multiple-shooting QP (the
defects ``c_k`` closed). The guess is the last solution, shifted by the time since it was
computed (linear interpolation along the horizon), with ``x_0`` replaced by the new estimate;
cold (no solution yet, or after a failure) it is the estimate held and ``u_d``.

A QP whose solver reports failure, or whose solution is not finite, is a failed solve: the
caller gets ``ok = False`` and the warm start is dropped (never an exception).

Core module: CasADi, numpy, scipy and ``brachiation_model`` only; no I/O.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Optional

import casadi as ca
import numpy as np
import scipy.linalg as sla

from brachiation_model import RobotParams

from .mpc_codegen import compiled, is_compiled
from .mpc_model import linearised_step, parameter_vector

__all__ = ['MpcSolution', 'MpcProblem']

_NX, _NU = 6, 2


class MpcSolution(NamedTuple):
    """One tick's solve.

    Attributes
    ----------
    ok : bool
        Every QP of the tick succeeded and its solution is finite.
    u : ndarray (2,)
        First input of the solution [N m] (NaN when not ``ok``).
    qp_iterations : int
        qpOASES working-set changes summed over the tick's QPs.
    status : str
        The QP solver's return status of the failed QP ('' when all succeeded).
    """

    ok: bool
    u: np.ndarray
    qp_iterations: int
    status: str


class MpcProblem:
    """The shooting problem of one model, horizon and weights; :meth:`solve` runs one tick.

    Parameters
    ----------
    params : RobotParams
        The model (the paper's robot).
    horizon : float
        ``T`` [s].
    intervals : int
        ``N``.
    q_diag : sequence of 6 float
        Diagonal of ``Q``.
    r : float
        Input weight.
    torque_limits : sequence of 2 float
        ``u_max`` [N m].
    iterations : int
        SQP iterations (QPs) per tick.
    """

    def __init__(self, params: RobotParams, horizon: float, intervals: int, q_diag, r: float,
                 torque_limits, iterations: int = 1):
        self.horizon, self.intervals = float(horizon), int(intervals)
        self.step = self.horizon / self.intervals
        self.iterations = int(iterations)
        n = self.intervals
        self._parameters = parameter_vector(params)
        step_function = compiled(linearised_step(self.step))
        self.compiled = is_compiled(step_function)
        """Whether the linearisation runs compiled C (:mod:`.mpc_codegen`)."""
        self._linearised = step_function.map(n)
        self._umax = np.tile(np.asarray(torque_limits, float), n)
        self._input_weight = self.step * float(r)
        self._stage_weight = self.step * np.diag(np.asarray(q_diag, float))
        self._weights = np.zeros((_NX * n, _NX * n))     # block diag(h Q, ..., h Q, P)
        for k in range(n - 1):
            self._weights[_NX * k:_NX * (k + 1), _NX * k:_NX * (k + 1)] = self._stage_weight
        self._options = {'printLevel': 'none', 'error_on_fail': False,
                         'initialStatusBounds': 'inactive',
                         'nWSR': 5 * _NU * n}
        self._qp = self._new_qp()
        self._xs: Optional[np.ndarray] = None     # the last solution (N+1, 6), (N, 2)
        self._us: Optional[np.ndarray] = None

    @property
    def solution(self):
        """``(states (N+1, 6), inputs (N, 2))`` of the last solve (None: cold)."""
        return None if self._xs is None else (self._xs.copy(), self._us.copy())

    def _new_qp(self) -> ca.Function:
        m = _NU * self.intervals
        return ca.conic('mpc_qp', 'qpoases', {'h': ca.Sparsity.dense(m, m),
                                              'a': ca.Sparsity(0, m)}, self._options)

    def set_terminal_cost(self, P: np.ndarray) -> None:
        """Use ``P`` (6x6, SPD) as the terminal weight; drops the warm start."""
        self._weights[-_NX:, -_NX:] = np.asarray(P, float)
        self.reset()

    def reset(self) -> None:
        """Forget the warm start (the next tick starts cold)."""
        self._xs = self._us = None

    def _guess(self, x0: np.ndarray, u_d: np.ndarray, elapsed: float):
        """The initial guess: the last solution moved on by ``elapsed`` [s], or cold."""
        n = self.intervals
        if self._xs is None:
            return np.tile(x0, (n + 1, 1)), np.tile(u_d, (n, 1))
        s = min(max(elapsed / self.step, 0.0), 1.0)
        xs, us = self._xs.copy(), self._us.copy()
        xs[:-1] += s * (self._xs[1:] - self._xs[:-1])
        us[:-1] += s * (self._us[1:] - self._us[:-1])
        xs[0] = x0
        return xs, us

    @staticmethod
    def _unconstrained_step(H, g, lower, upper):
        """``(du, 0, '')``: the minimiser of ``1/2 du^T H du + g^T du`` by Cholesky when it lies
        within the bounds (then it is the QP's solution: the QP is convex), else
        ``(None, 0, '')`` (qpOASES is needed); ``H`` not positive definite: also None."""
        try:
            factor = np.linalg.cholesky(H)
        except np.linalg.LinAlgError:
            return None, 0, ''
        du = -sla.cho_solve((factor, True), g, check_finite=False)
        if np.all(du >= lower) and np.all(du <= upper):
            return du, 0, ''
        return None, 0, ''

    def _condensed_step(self, xs, us, x_d, u_d):
        """One QP: ``(xs, us)`` after the full step, the working-set changes and a failure
        status ('' when it succeeded)."""
        n = self.intervals
        x_next, A, B = self._linearised(xs[:-1].T, us.T, self._parameters)
        x_next = np.asarray(x_next).T                       # (N, 6)
        A = np.asarray(A).reshape(_NX, n, _NX)             # A[:, k, :] = A_k
        B = np.asarray(B).reshape(_NX, n, _NU)
        defects = x_next - xs[1:]                           # c_k
        gamma = np.zeros((n, _NX, _NU * n))                 # d(delta x_{k+1}) / d(delta U)
        phi = np.zeros((n, _NX))
        gamma[0, :, 0:_NU] = B[:, 0, :]
        phi[0] = defects[0]
        for k in range(1, n):
            A_k = A[:, k, :]
            gamma[k] = A_k @ gamma[k - 1]
            gamma[k, :, _NU * k:_NU * (k + 1)] = B[:, k, :]
            phi[k] = A_k @ phi[k - 1] + defects[k]
        gamma = gamma.reshape(_NX * n, _NU * n)
        weighted = self._weights @ gamma
        error = (xs[1:] - x_d + phi).reshape(-1)
        H = 2.0 * (gamma.T @ weighted)
        H[np.diag_indices_from(H)] += 2.0 * self._input_weight
        g = 2.0 * (weighted.T @ error + self._input_weight * (us - u_d).reshape(-1))
        u_flat = us.reshape(-1)
        lower, upper = -self._umax - u_flat, self._umax - u_flat
        du, iterations, status = self._unconstrained_step(H, g, lower, upper)
        if du is None:
            result = self._qp(h=H, g=g, lbx=lower, ubx=upper)
            stats = self._qp.stats()
            iterations = int(stats.get('iter_count', 0) or 0)
            du = np.asarray(result['x']).reshape(-1)
            status = '' if stats.get('success', False) else str(stats.get('return_status',
                                                                           'failed'))
        if status or not np.all(np.isfinite(du)):
            return None, None, iterations, status or 'non-finite QP solution'
        xs_new = xs.copy()
        xs_new[1:] += (gamma @ du + phi.reshape(-1)).reshape(n, _NX)
        if not np.all(np.isfinite(xs_new)):
            return None, None, iterations, 'non-finite prediction'
        return xs_new, (u_flat + du).reshape(n, _NU), iterations, ''

    def solve(self, x0, x_d, u_d, elapsed: float) -> MpcSolution:
        """One tick from the estimate ``x0`` toward ``(x_d, u_d)``; ``elapsed`` [s] since the
        last tick (moves the warm start). Never raises on a numerical failure: a failed QP
        drops the warm start and rebuilds the QP solver (its working set is not trusted)."""
        x0 = np.asarray(x0, float)
        x_d, u_d = np.asarray(x_d, float), np.asarray(u_d, float)
        xs, us = self._guess(x0, u_d, elapsed)
        total = 0
        for _ in range(self.iterations):
            try:
                xs, us, count, status = self._condensed_step(xs, us, x_d, u_d)
            except (RuntimeError, ArithmeticError, ValueError) as error:
                xs, count, status = None, 0, f'{type(error).__name__}: {error}'
            total += count
            if xs is None:
                self.reset()
                self._qp = self._new_qp()
                return MpcSolution(False, np.full(_NU, math.nan), total, status)
        self._xs, self._us = xs, us
        return MpcSolution(True, us[0].copy(), total, '')
