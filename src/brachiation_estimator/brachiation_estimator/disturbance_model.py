r"""The filter's model augmented by torque disturbances: a disturbance observer inside the filter.

With a non-zero ``disturbance_Q`` (:class:`~.filter_config.FilterConfig`) the H-infinity filter
estimates :math:`x_a = [x; d]`, ``d`` the generalized torque disturbances on the three joints
[N m] (``d_3`` on the passive joint), with the nominal model

.. math:: M(\theta)\ddot\theta + C(\theta, \dot\theta) + G(\theta) + F_v(\dot\theta)
          = S u + d, \qquad \dot d = w_d, \quad E[w_d(t) w_d(s)^T] = Q_d\,\delta(t - s),

a random walk. Its Jacobian is

.. math:: A_a = \begin{bmatrix} A & G_d \\ 0 & 0 \end{bmatrix}, \qquad
          G_d = \frac{\partial \dot x}{\partial d}: \text{ the rows of the rates are }
          M(\theta)^{-1}, \text{ those of the angles } 0,

``A`` the model's Jacobian at :math:`(x, u + d_{1:2})` with :math:`d_3` on joint 3 (the
:math:`\partial M/\partial\theta\,\ddot\theta` terms then include the disturbance). The filter
runs its recursion on the 9 states with :math:`Q_a = \mathrm{diag}(Q, Q_d)`,
:math:`W_a = \mathrm{diag}(W, 0)` and :math:`C_a = [C\;0]`.

Why: a plant that differs from the model (a mass or an inertia off, an unknown constant torque)
drives the estimate with the acceleration the model does not predict. A filter of low bandwidth,
the one that filters angle noise, turns that into a bias of the rates (and, at rest, of the
angles); with ``d`` the error is a torque the filter estimates at the bandwidth of ``Q_d``, so
the rates stay unbiased while ``Q`` on the rates stays low.

The module imports only numpy and :mod:`brachiation_model`.
"""
from __future__ import annotations

import numpy as np

from brachiation_model import linearize, mass_matrix, rk4_step

from .filter_config import N_INPUTS, N_STATES

__all__ = ['disturbed_prediction']


def disturbed_prediction(x: np.ndarray, u: np.ndarray, dt: float, params,
                         substeps: int = 1) -> tuple[np.ndarray, np.ndarray]:
    r"""Prediction :math:`[x; d]^-` over ``dt`` and the Jacobian :math:`A_a` at ``(x, u)``.

    Parameters
    ----------
    x : ndarray (9,)
        ``[th1, dth1, th2, dth2, th3, dth3, d1, d2, d3]`` [rad, rad/s, N m].
    u : ndarray (2,)
        Joint torques [N m], held over ``dt`` like ``d``.
    dt : float
        Prediction horizon [s].
    params : RobotParams
        The filter's nominal model.
    substeps : int
        RK4 substeps.

    Returns
    -------
    x_pred : ndarray (9,)
        RK4 of the model with ``S(u + d_{1:2}) + e_3 d_3``; ``d`` unchanged (a random walk).
    A : ndarray (9, 9)
        :math:`A_a` (module docstring).
    """
    state, d = x[:N_STATES], x[N_STATES:]
    torque = u + d[:N_INPUTS]
    passive = float(d[N_INPUTS])
    n = x.shape[0]
    A = np.zeros((n, n))
    A[:N_STATES, :N_STATES] = linearize(state, torque, params, passive)[0]
    A[1:N_STATES:2, N_STATES:] = np.linalg.inv(mass_matrix(state[0::2], params))
    x_pred = np.empty(n)
    x_pred[:N_STATES] = rk4_step(state, torque, dt, params, substeps, passive)
    x_pred[N_STATES:] = d
    return x_pred, A
