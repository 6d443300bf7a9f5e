"""Baseline controllers to compare the paper's H-infinity controller against.

* :class:`LqrController` -- a fixed LQR gain, linearized once at the setpoint (the
  ``rho -> inf``, linearize-once limit of the paper's method);
* :class:`PdGravityController` -- PD on the actuated joints plus gravity compensation.

Core module: imports numpy, scipy and ``brachiation_model`` only; no I/O.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np
import scipy.linalg as sla

from brachiation_model import gravity, linearize

from .controller_base import Controller, ControlOutput
from .controller_config import ControllerConfig
from .riccati_types import RiccatiStatus, SolveMethod

__all__ = ['LqrController', 'PdGravityController', 'setpoint_lqr']

_nan = math.nan


def setpoint_lqr(x_d: np.ndarray, u_eq: np.ndarray, params, config: ControllerConfig):
    """``(K, P)`` of the LQR at the setpoint, or ``(None, message)`` when it cannot be solved.

    ``A^T P + P A + Q - (1/r) P B B^T P = 0`` with ``(A, B)`` the model linearised at
    ``(x_d, u_eq)``, ``Q = diag(q_diag)``; ``K = (1/r) B^T P`` (read-only), ``P`` symmetrised.
    """
    A, B = linearize(x_d, u_eq, params)
    try:
        P = sla.solve_continuous_are(A, B, config.Q, config.r * np.eye(B.shape[1]))
    except (np.linalg.LinAlgError, ValueError) as exc:
        return None, f'LQR Riccati failed at this setpoint: {exc}'
    P = 0.5 * (P + P.T)
    K = (B.T @ P) / config.r
    K.setflags(write=False)
    return K, P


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
        K, P = setpoint_lqr(self._x_d, self._u_eq, self._params, self._cfg)
        if K is None:
            self._K = self._P = None
            self._error = P
            return
        self._K, self._P = K, P
        self._min_eig = float(np.linalg.eigvalsh(P)[0])
        self._error = ''

    def compute(self, x_hat, t: Optional[float] = None) -> ControlOutput:
        x, msg = self._check_tick_input(x_hat, t)
        if x is None:
            return self._bad_input_output(msg, 0)
        e = self._tracking_error(x)
        if self._K is None:
            return self._zero_torque_output(self._error, 1, RiccatiStatus.SOLVER_FAILED, e)
        u_unc = self._u_ff - self._K @ self._feedback_error(e)
        u, sat = self._clip(u_unc)
        return ControlOutput(u=u, u_unclipped=u_unc, saturated=sat, K=self._K,
                             P_min_eig=self._min_eig, residual=0.0, riccati_ok=True,
                             riccati_reused=False, failures=0, solve_time_us=0.0, nk_iterations=0,
                             rho=math.inf, V=0.5 * float(e @ self._P @ e), e=e,
                             message=self._setpoint_warning, status=RiccatiStatus.OK,
                             method=SolveMethod.SCHUR)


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
        self._actuated = list(config.model.actuated_joints)
        K = np.zeros((self._m, self._n))
        for row, joint in enumerate(self._actuated):      # joints 1, 2: x[0], x[2]
            K[row, 2 * joint], K[row, 2 * joint + 1] = self._kp[row], self._kd[row]
        K.setflags(write=False)
        self._Kpd = K

    def reset(self) -> None:
        """Stateless."""

    def compute(self, x_hat, t: Optional[float] = None) -> ControlOutput:
        x, msg = self._check_tick_input(x_hat, t)
        if x is None:
            return self._bad_input_output(msg, 0)
        e = self._tracking_error(x)
        u_unc = -(self._Kpd @ self._feedback_error(e))
        if self._cfg.use_feedforward:
            u_unc = u_unc + gravity(x[0::2], self._params)[self._actuated]
        u, sat = self._clip(u_unc)
        return ControlOutput(u=u, u_unclipped=u_unc, saturated=sat, K=self._Kpd, P_min_eig=_nan,
                             residual=_nan, riccati_ok=True, riccati_reused=False, failures=0,
                             solve_time_us=0.0, nk_iterations=0, rho=_nan, V=_nan, e=e,
                             message=self._setpoint_warning, status=RiccatiStatus.OK,
                             method=SolveMethod.NONE)
