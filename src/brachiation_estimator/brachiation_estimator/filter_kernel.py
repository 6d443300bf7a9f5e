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

The policy around them (missing measurements, the innovation gate, counters, resets) stays in the
class. Shape-generic in ``n`` states and ``m`` measurements except for the model's RK4 and
Jacobians. ``test_kernels`` holds both to the numpy path (1e-12) and to a textbook filter.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from brachiation_model.compiled import (JIT, chol_lower, jacobians, matmul as _mm, rk4_into,
                                        tmatmul as _tmm)

from .filter_config import N_INPUTS

__all__ = ['NOT_DEFINITE', 'NOT_FINITE', 'OK', 'predict', 'update', 'warm_up']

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
def predict(k, x, u, dt, substeps, P, Z, has_factor, Q, Q_factor_dt):
    """Time update; ``(code, x_pred, P_pred)`` (``code`` OK or NOT_FINITE).

    ``Z`` is a factor ``Z^T Z = P`` when ``has_factor``; ``Q_factor_dt = sqrt(dt) F``.
    """
    n = x.shape[0]
    x_pred = rk4_into(k, x, u, dt / substeps, substeps, np.empty(n))
    A, _ = jacobians(k, x, u)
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


_WARM = []


def warm_up(filter_class, config) -> None:
    """Load (or compile) the kernels once per process, when the first compiled filter is built
    rather than at its first step: one update and one prediction of a throwaway filter."""
    if _WARM:
        return
    _WARM.append(True)
    flt = filter_class(config)
    flt.update(flt.x[list(config.measured_indices)])
    flt.predict(np.zeros(N_INPUTS), 1e-3)
