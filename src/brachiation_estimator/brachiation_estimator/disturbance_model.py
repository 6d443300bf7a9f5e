r"""The filter's model augmented by torque disturbances and by mass and inertia errors.

With a non-zero ``disturbance_Q`` and/or ``parameter_Q`` (:class:`~.filter_config.FilterConfig`)
the H-infinity filter estimates :math:`x_a = [x; d; p]`:

* ``d`` (3,), the generalized torque disturbances on the three joints [N m] (``d_3`` on the
  passive joint), a random walk: a disturbance observer inside the filter,

  .. math:: M(\theta)\ddot\theta + C(\theta, \dot\theta) + G(\theta) + F_v(\dot\theta)
            = S u + d, \qquad \dot d = w_d, \quad E[w_d w_d^T] = Q_d\,\delta;

* ``p`` (6,), the relative errors of the model's masses and inertias
  :math:`\vartheta = (m_1, m_2, m_3, I_1, I_2, I_3)`, :math:`\vartheta_j = \vartheta_{j,0}
  (1 + p_j)`, a random walk of intensity ``parameter_Q``. ``M``, ``C`` and ``G`` are linear in
  :math:`\vartheta` (their coefficients ``params._dyn``: ``p1, a2, a3, h2, h3, d2, d3, g1, g2,
  g3``), so the model's coefficients are :math:`k(p) = k_0 + K p` exactly, ``K`` the change of
  ``k`` when :math:`\vartheta_j` doubles.

The Jacobian is

.. math:: A_a = \begin{bmatrix} A & G_d & G_p \\ 0 & 0 & 0 \\ 0 & 0 & 0 \end{bmatrix}, \qquad
          G_d = \begin{bmatrix} 0 \\ M^{-1} \end{bmatrix}, \quad
          G_p = -\begin{bmatrix} 0 \\ M^{-1} Y(\theta, \dot\theta, \ddot\theta) K \end{bmatrix}

(rows of the angles 0, of the rates as shown), ``A`` the model's Jacobian at ``k(p)`` and
:math:`(x, u + d_{1:2})` with :math:`d_3` on joint 3, and :math:`Y k' = M(k')\ddot\theta +
C(k') + G(k')` the regressor (the model's own ``mass_matrix``, ``coriolis`` and ``gravity`` with
coefficients ``k'``): the derivative of :math:`M \ddot\theta = S u + d - C - G - F_v` in
:math:`p`. The filter runs its recursion on the augmented state with
:math:`Q_a = \mathrm{diag}(Q, Q_d, q_p I)`, :math:`W_a = \mathrm{diag}(W, 0, 0)`,
:math:`C_a = [C\;0\;0]`.

Why: a plant that differs from the model drives the estimate with the acceleration the model
does not predict. A filter of low bandwidth, the one that filters angle noise, turns that into
a bias of the rates (and, at rest, of the angles). ``d`` takes up the slow part of that error
(a constant torque, the gravity error at rest); an inertia error, though, is a torque
proportional to the acceleration (``ΔM θ̈``), which a random walk follows only at its own
bandwidth, while ``p`` makes it part of the model.

The model functions read only the coefficients ``params._dyn`` of a :class:`RobotParams`;
:class:`_Coefficients` carries estimated ones in their place. The module imports only numpy
and :mod:`brachiation_model`.
"""
from __future__ import annotations

import dataclasses
import functools

import numpy as np

from brachiation_model import (RobotParams, coriolis, gravity, linearize, mass_matrix, rk4_step,
                               x_dot)
from brachiation_model.params import PAPER

from .filter_config import N_DISTURBANCES, N_INPUTS, N_PARAMETERS, N_STATES

__all__ = ['augmented_prediction', 'block_diagonal', 'coefficient_basis']

_PARAMETER_NAMES = ('m1', 'm2', 'm3', 'I1', 'I2', 'I3')
_N_COEFFICIENTS = 10          # p1, a2, a3, h2, h3, d2, d3, g1, g2, g3 (friction: not estimated)


class _Coefficients:
    """The model's coefficients ``_dyn`` (13,) without a :class:`RobotParams` around them."""

    __slots__ = ('_dyn',)
    robot = PAPER   # the model functions' choice of model (the hand-derived paper model's)

    def __init__(self, coefficients) -> None:
        self._dyn = tuple(coefficients)


@functools.lru_cache(maxsize=8)
def coefficient_basis(params: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """``(k0, K)``: the coefficients ``params._dyn`` (13,) and their change (13, 6) per unit
    relative error of ``(m1, m2, m3, I1, I2, I3)`` (exact: ``k`` is linear in them; friction
    rows 0)."""
    k0 = np.array(params._dyn)
    K = np.zeros((k0.size, N_PARAMETERS))
    for j, name in enumerate(_PARAMETER_NAMES):
        doubled = dataclasses.replace(params, **{name: 2.0 * getattr(params, name)})
        K[:_N_COEFFICIENTS, j] = (np.array(doubled._dyn) - k0)[:_N_COEFFICIENTS]
    return k0, K


def block_diagonal(state_block: np.ndarray, disturbance_block, parameter_block,
                   n_disturbances: int, n_parameters: int) -> np.ndarray:
    """``diag(state_block, disturbance_block, parameter_block I)`` of the states present (the
    state block alone without augmented states): the augmented ``Q``, ``W``, ``P0``."""
    if not n_disturbances and not n_parameters:
        return state_block
    full = np.zeros((N_STATES + n_disturbances + n_parameters,) * 2)
    full[:N_STATES, :N_STATES] = state_block
    split = N_STATES + n_disturbances
    if n_disturbances:
        full[N_STATES:split, N_STATES:split] = disturbance_block
    if n_parameters:
        full[split:, split:] = parameter_block * np.eye(n_parameters)
    return full


def augmented_start(x: np.ndarray, P: np.ndarray, disturbance_P0, parameter_P0,
                    n_disturbances: int, n_parameters: int) -> tuple[np.ndarray, np.ndarray]:
    """A start ``(x, P)`` of the robot's 6 states extended to the augmented ones: ``d = p = 0``
    and the covariances ``disturbance_P0``, ``parameter_P0 I`` (uncorrelated); an ``x`` or ``P``
    of another shape is returned as it is (the caller checks the shapes)."""
    n = N_STATES + n_disturbances + n_parameters
    if x.shape == (N_STATES,) != (n,):
        x = np.concatenate((x, np.zeros(n - N_STATES)))
    if P.shape == (N_STATES, N_STATES) != (n, n):
        P = block_diagonal(P, disturbance_P0, parameter_P0, n_disturbances, n_parameters)
    return x, P


def augmented_prediction(x: np.ndarray, u: np.ndarray, dt: float, params: RobotParams,
                         substeps: int, n_disturbances: int,
                         n_parameters: int) -> tuple[np.ndarray, np.ndarray]:
    r"""Prediction :math:`x_a^-` over ``dt`` and the Jacobian :math:`A_a` at ``(x_a, u)``.

    Parameters
    ----------
    x : ndarray (6 + n_disturbances + n_parameters,)
        ``[x; d; p]`` [rad, rad/s; N m; -] (``d`` or ``p`` absent when their count is 0).
    u : ndarray (2,)
        Joint torques [N m], held over ``dt`` like ``d`` and ``p``.
    dt : float
        Prediction horizon [s].
    params : RobotParams
        The filter's nominal model.
    substeps : int
        RK4 substeps.
    n_disturbances, n_parameters : int
        3 or 0; 6 or 0.

    Returns
    -------
    x_pred : ndarray
        RK4 of the model with coefficients ``k(p)`` and the torques ``S(u + d_{1:2}) + e_3 d_3``;
        ``d`` and ``p`` unchanged (random walks).
    A : ndarray
        :math:`A_a` (module docstring).
    """
    n = x.shape[0]
    state = x[:N_STATES]
    torque, passive = u, 0.0
    if n_disturbances:
        d = x[N_STATES:N_STATES + N_DISTURBANCES]
        torque = u + d[:N_INPUTS]
        passive = float(d[N_INPUTS])
    model = params
    if n_parameters:
        k0, K = coefficient_basis(params)
        model = _Coefficients(k0 + K @ x[N_STATES + n_disturbances:])
    A = np.zeros((n, n))
    A[:N_STATES, :N_STATES] = linearize(state, torque, model, passive)[0]
    inverse_mass = np.linalg.inv(mass_matrix(state[0::2], model))
    if n_disturbances:
        A[1:N_STATES:2, N_STATES:N_STATES + N_DISTURBANCES] = inverse_mass
    if n_parameters:
        theta, rates = state[0::2], state[1::2]
        accel = x_dot(state, torque, model)[1::2] + inverse_mass[:, 2] * passive
        regressor = np.empty((3, N_PARAMETERS))
        for j in range(N_PARAMETERS):
            basis = _Coefficients(K[:, j])
            regressor[:, j] = (mass_matrix(theta, basis) @ accel + coriolis(theta, rates, basis)
                               + gravity(theta, basis))
        A[1:N_STATES:2, N_STATES + n_disturbances:] = -inverse_mass @ regressor
    x_pred = np.empty(n)
    x_pred[:N_STATES] = rk4_step(state, torque, dt, model, substeps, passive)
    x_pred[N_STATES:] = x[N_STATES:]
    return x_pred, A
