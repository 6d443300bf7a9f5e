r"""The filter step compiled with numba: the update and the prediction of
:class:`~.hinf_filter.HInfinityKalmanFilter`, each one call.

:func:`update` is the measurement update of :meth:`HInfinityKalmanFilter._update` (paper eq. 74 in
the congruent form of :mod:`.hinf_recursion`): with :math:`P^- = L L^T`,
:math:`N(t) = I + L^T (C^T R^{-1} C - t W) L`, the existence check at
:math:`t = \theta/(1 - \text{margin})` (a Cholesky attempt), :math:`N(\theta) = G G^T`,
:math:`Z = G^{-1} L^T`, :math:`P^+ = Z^T Z`, :math:`K = P^+ C^T R^{-1}`,
:math:`\hat x^+ = \hat x^- + K \nu`; on a failed check the Kalman step (:math:`t = 0`).

:func:`predict` is the time update of :meth:`HInfinityKalmanFilter._predict` (eq. 75) with
``phi_method='taylor2'``: :math:`\hat x^- = \mathrm{RK4}(\hat x, u, dt)` (the model's compiled
RK4, :mod:`brachiation_model.compiled`), :math:`A = \partial f/\partial x`,
:math:`M = I + A dt/2`, :math:`\Phi = I + A dt M`, and
:math:`P^- = S^T S`, :math:`S = [Z \Phi^T; \sqrt{dt} F M^T]` (``F^T F = Q``); without a factor
``Z`` of the posterior, :math:`Z = L^T` from a Cholesky factorization of ``P``, and without that,
the plain :math:`\Phi P \Phi^T + dt M Q M^T`.

:func:`predict_augmented` is the same time update on the state augmented by the torque
disturbances and the mass / inertia errors (:mod:`.disturbance_model`); its model part,
:func:`augmented_model`, replaces the numpy reference's six Python calls of the model's ``M``,
``C``, ``G`` by the regressor written out (``test_estimator_disturbance`` holds the two equal to
1e-12 per call and 1e-9 over a closed loop).

The policy around them (missing measurements, the innovation gate, counters, resets) stays in the
class. Shape-generic in ``n`` states and ``m`` measurements except for the model's RK4 and
Jacobians. ``test_kernels`` holds both to the numpy path (1e-12) and to a textbook filter.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from brachiation_model.compiled import (JIT, accel as _accel, chol_lower, jacobians,
                                        matmul as _mm, rk4 as _rk4, rk4_into, tmatmul as _tmm)
from brachiation_model.compiled import _constants, _jacobians_tuple as _jacobians

from .filter_config import N_INPUTS

__all__ = ['NOT_DEFINITE', 'NOT_FINITE', 'OK', 'augmented_model', 'predict', 'predict_augmented',
           'update', 'warm_up']

OK, NOT_DEFINITE, NOT_FINITE = 0, 1, 2
"""Outcome codes of the kernels: done; a factorization the update needs failed (only with NaN/inf
in ``P``); a result is not finite. The class resets the filter on either failure."""


@njit(**JIT)
def _lower_inverse(G):
    """Inverse of the invertible lower-triangular ``G`` (lower triangular)."""
    n = G.shape[0]
    X = np.zeros((n, n))
    for j in range(n):
        X[j, j] = 1.0 / G[j, j]
        for i in range(j + 1, n):
            s = 0.0
            for c in range(j, i):
                s -= G[i, c] * X[c, j]
            X[i, j] = s / G[i, i]
    return X


@njit(**JIT)
def _finite_sum(x, P):
    """As the class's ``_finite``: the sum of every entry is finite."""
    return math.isfinite(x.sum() + P.sum())


@njit(**JIT)
def update(x, P, innovation, H, H0, check, CtRinv):
    """Measurement update; ``(code, fallback, x_post, P_post, Z, K)``, ``fallback`` True when the
    existence check failed and the Kalman step was taken (the inputs back when ``code`` is not OK).

    ``H`` stacks ``C^T R^-1 C - t W`` for the step's ``t`` values (two with ``check``: the
    existence check's, then the step's), ``H0 = C^T R^-1 C``.
    """
    n = P.shape[0]
    L, ok = chol_lower(P)
    if not ok:
        return NOT_DEFINITE, False, x, P, P, CtRinv
    Lt = L.T.copy()
    fallback = False
    G = L
    ok = False
    if not check or chol_lower(_tmm(L, _mm(H[0], L)) + np.eye(n))[1]:
        G, ok = chol_lower(_tmm(L, _mm(H[H.shape[0] - 1], L)) + np.eye(n))
    if not ok:
        fallback = True
        G, ok = chol_lower(_tmm(L, _mm(H0, L)) + np.eye(n))
        if not ok:
            return NOT_DEFINITE, fallback, x, P, P, CtRinv
    Z = _mm(_lower_inverse(G), Lt)
    P_post = _tmm(Z, Z)
    K = _mm(P_post, CtRinv)
    x_post = x + K @ innovation
    if not _finite_sum(x_post, P_post):
        return NOT_FINITE, fallback, x, P, P, K
    return OK, fallback, x_post, P_post, Z, K


@njit(**JIT)
def _propagate(x, P, x_pred, A, dt, Z, has_factor, Q, Q_factor_dt):
    """``(code, x_pred, P_pred)`` of :func:`predict` from the model's ``x_pred`` and ``A``."""
    n = x.shape[0]
    eye = np.eye(n)
    Ad = A * dt
    M = eye + 0.5 * Ad
    Phi = eye + _mm(Ad, M)
    if not has_factor:
        L, ok = chol_lower(P)
        Z = L.T.copy()
        has_factor = ok
    if has_factor:
        top = _mm(Z, Phi.T)
        bottom = _mm(Q_factor_dt, M.T)
        P_pred = _tmm(top, top) + _tmm(bottom, bottom)
    else:
        P_pred = Phi @ P @ Phi.T + dt * (M @ Q @ M.T)
        P_pred = 0.5 * (P_pred + P_pred.T)
    if not _finite_sum(x_pred, P_pred):
        return NOT_FINITE, x, P
    return OK, x_pred, P_pred


@njit(**JIT)
def predict(k, x, u, dt, substeps, P, Z, has_factor, Q, Q_factor_dt):
    """Time update; ``(code, x_pred, P_pred)`` (``code`` OK or NOT_FINITE).

    ``Z`` is a factor ``Z^T Z = P`` when ``has_factor``; ``Q_factor_dt = sqrt(dt) F``.
    """
    n = x.shape[0]
    x_pred = rk4_into(k, x, u, dt / substeps, substeps, np.empty(n))
    A, _ = jacobians(k, x, u)
    return _propagate(x, P, x_pred, A, dt, Z, has_factor, Q, Q_factor_dt)


@njit(**JIT)
def predict_augmented(k0, K, x, u, dt, substeps, n_disturbances, n_parameters, P, Z,
                      has_factor, Q, Q_factor_dt):
    """:func:`predict` of the state augmented by disturbances ``d`` and parameter errors ``p``:
    the model's part is :func:`augmented_model`, the covariance's that of :func:`predict`."""
    x_pred, A = augmented_model(k0, K, x, u, dt, substeps, n_disturbances, n_parameters)
    return _propagate(x, P, x_pred, A, dt, Z, has_factor, Q, Q_factor_dt)


@njit(**JIT)
def augmented_model(k0, K, x, u, dt, substeps, n_disturbances, n_parameters):
    r"""``(x_pred, A)`` of :func:`~.disturbance_model.augmented_prediction` (the numpy reference)
    in one compiled call.

    ``k0`` (13,), ``K`` (13, 6): the coefficients and their change per relative mass / inertia
    error (:func:`~.disturbance_model.coefficient_basis`), ``k = k0 + K p``. The regressor is
    written out: :math:`Y_k = \partial (M(k)\ddot\theta + C(k) + G(k))/\partial k` (3, 10) in
    the coefficients ``p1, a2, a3, h2, h3, d2, d3, g1, g2, g3`` (the model is linear in them),
    so :math:`G_p = -M^{-1} Y_k K_{1:10}`; ``M^{-1}`` in the closed form of the model's
    Jacobians (Schur complement, ``M23 = 0``).
    """
    n = x.shape[0]
    T1, T2, T3 = u[0], u[1], 0.0
    if n_disturbances:
        T1 += x[6]
        T2 += x[7]
        T3 = x[8]
    k = k0.copy()
    split = 6 + n_disturbances
    for j in range(n_parameters):
        pj = x[split + j]
        for i in range(k.shape[0]):
            k[i] += K[i, j] * pj
    c = _constants(k)
    t1, w1, t2, w2, t3, w3 = x[0], x[1], x[2], x[3], x[4], x[5]
    s = _rk4(c, (t1, w1, t2, w2, t3, w3), T1, T2, dt / substeps, substeps, T3)
    x_pred = x.copy()
    for i in range(6):
        x_pred[i] = s[i]
    A6, _ = _jacobians(c, t1, w1, t2, w2, t3, w3, T1, T2, T3)
    A = np.zeros((n, n))
    A[:6, :6] = A6
    p1, a2, a3, h2, h3, d2, d3 = k[0], k[1], k[2], k[3], k[4], k[5], k[6]
    c2, s2, c3, s3 = math.cos(t2), math.sin(t2), math.cos(t3), math.sin(t3)
    m12 = d2 + h2 * c2
    m13 = d3 + h3 * c3
    k2 = m12 / d2
    k3 = m13 / d3
    inv_s = 1.0 / (p1 + a2 * c2 + a3 * c3 - k2 * m12 - k3 * m13)
    inverse_mass = np.array(((inv_s, -k2 * inv_s, -k3 * inv_s),
                             (-k2 * inv_s, 1.0 / d2 + k2 * k2 * inv_s, k2 * k3 * inv_s),
                             (-k3 * inv_s, k2 * k3 * inv_s, 1.0 / d3 + k3 * k3 * inv_s)))
    if n_disturbances:
        for i in range(3):
            for j in range(3):
                A[1 + 2 * i, 6 + j] = inverse_mass[i, j]
    if n_parameters:
        q1, q2, q3 = _accel(c, t1, w1, t2, w2, t3, w3, T1, T2, T3)
        c1, c12, c13 = math.cos(t1), math.cos(t1 + t2), math.cos(t1 + t3)
        w11 = w1 * w1
        Yk = np.zeros((3, 10))
        Yk[0, 0] = q1
        Yk[0, 1] = c2 * q1 - s2 * w2 * (w1 + 0.5 * w2)
        Yk[0, 2] = c3 * q1 - s3 * w3 * (w1 + 0.5 * w3)
        Yk[0, 3] = c2 * q2
        Yk[0, 4] = c3 * q3
        Yk[0, 5] = q2
        Yk[0, 6] = q3
        Yk[0, 7] = -c1
        Yk[0, 8] = -c12
        Yk[0, 9] = -c13
        Yk[1, 3] = c2 * q1 + s2 * w11
        Yk[1, 5] = q1 + q2
        Yk[1, 8] = -c12
        Yk[2, 4] = c3 * q1 + s3 * w11
        Yk[2, 6] = q1 + q3
        Yk[2, 9] = -c13
        Gp = _mm(inverse_mass, _mm(Yk, K[:10]))
        for i in range(3):
            for j in range(n_parameters):
                A[1 + 2 * i, split + j] = -Gp[i, j]
    return x_pred, A


_WARM = set()


def warm_up(filter_class, config) -> None:
    """Load (or compile) the kernels once per process, when the first compiled filter is built
    rather than at its first step: one update and one prediction of a throwaway filter (once
    for the robot's state, once for an augmented one: their predictions are different kernels)."""
    key = bool(config.disturbance_states or config.parameter_states)
    if key in _WARM:
        return
    _WARM.add(key)
    flt = filter_class(config)
    flt.update(flt.x[list(config.measured_indices)])
    flt.predict(np.zeros(N_INPUTS), 1e-3)
