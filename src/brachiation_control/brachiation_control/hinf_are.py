"""The paper's H-infinity algebraic Riccati equation as mathematics (no per-tick policy).

The paper (eqs. 54 and 61) designs the feedback gain of the linearized tracking-error
dynamics :math:`\\dot e = A e + B u + L \\tilde d` (eq. 55, ``L = I``) from the positive
definite solution of

.. math::

    A^T P + P A + Q - P \\left(\\frac{2}{r} B B^T - \\frac{1}{\\rho^2} L L^T\\right) P = 0,

with the control law :math:`u = -\\frac{1}{r} B^T P e` (eqs. 53, 62).  Writing
:math:`S = \\frac{2}{r} B B^T - \\frac{1}{\\rho^2} L L^T` (:func:`hinf_quadratic_term`) the
equation is the standard continuous ARE :math:`A^T P + P A + Q - P S P = 0` with an
*indefinite* quadratic term.  It equals
``scipy.linalg.solve_continuous_are(A, [B, L], Q, diag((r/2) I, -rho^2 I))``
(:func:`solve_hinf_are_scipy`).

This module holds the equation and what makes ``P`` a solution of it:

* :func:`hinf_quadratic_term`, :func:`hinf_are_residual`, :func:`hinf_gain` (eq. 53);
* :func:`verify_hinf_solution` -- symmetric, positive definite, residual, closed loop of eq. (62)
  and ``A - S P`` Hurwitz (the stabilizing solution);
* the input checks of the problem ``(A, B, Q, r, rho, L)``.

Elsewhere: the solvers (Newton-Kleinman, ordered Schur, scipy) and the attenuation level
(:func:`~.hinf_are_solvers.is_feasible`, :func:`~.hinf_are_solvers.rho_min`) in
:mod:`.hinf_are_solvers`; the error, status and check types and the tolerances in
:mod:`.riccati_types`.

The per-tick solver that combines these (never raising) is
:class:`brachiation_control.riccati_solver.HInfRiccatiSolver`.  The ``*_raw`` functions skip
input checks for that caller.

This module imports only numpy and scipy and does no I/O.
"""
from __future__ import annotations

import functools
import math
from typing import Optional, Tuple

import numpy as np
from scipy.linalg import lapack as _lapack

from .lyapunov import check_matrix
from .riccati_types import (RESIDUAL_TOL, SYMMETRY_TOL, RiccatiCheck, RiccatiShapeError,
                            RiccatiStatus)

__all__ = [
    'hinf_quadratic_term',
    'hinf_are_residual',
    'hinf_gain',
    'verify_hinf_solution',
]


# ----------------------------------------------------------------------------------------
# Input checks
# ----------------------------------------------------------------------------------------
# The shape checks of the Lyapunov module, raising this module's error type.
as_matrix = functools.partial(check_matrix, error=RiccatiShapeError)


def check_weights(Q, r, rho, L) -> Tuple[np.ndarray, np.ndarray]:
    """Validated ``(Q, L)`` of the Riccati equation; ``L = I`` when None.

    Raises
    ------
    RiccatiShapeError
        ``Q`` not square/finite/symmetric, ``L`` not ``(n, p)``, ``r`` or ``rho`` not > 0.
    """
    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 2 or Q.shape[0] != Q.shape[1]:
        raise RiccatiShapeError(f'Q must be square, got shape {Q.shape}')
    n = Q.shape[0]
    Q = as_matrix(Q, n, n, 'Q', symmetric=True)
    if L is None:
        L = np.eye(n)
    else:
        L = np.asarray(L, dtype=float)
        if L.ndim == 1:
            L = L.reshape(-1, 1)
        L = as_matrix(L, n, L.shape[1], 'L')
    if not (np.isfinite(r) and r > 0.0):
        raise RiccatiShapeError(f'r must be a finite positive number, got {r!r}')
    if not (np.isfinite(rho) and rho > 0.0):
        raise RiccatiShapeError(f'rho must be a finite positive number, got {rho!r}')
    return Q, L


def check_problem(A, B, Q, r, rho, L) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validated ``(A, B, Q, L)`` (``B`` and ``L`` as 2-d arrays, ``L = I`` when None).

    Raises
    ------
    RiccatiShapeError
        Inconsistent shapes, non-finite entries, non-symmetric ``Q``, ``r`` or ``rho`` not > 0.
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise RiccatiShapeError(f'A must be square, got shape {A.shape}')
    n = A.shape[0]
    A = as_matrix(A, n, n, 'A')
    B = np.asarray(B, dtype=float)
    if B.ndim == 1:
        B = B.reshape(-1, 1)
    B = as_matrix(B, n, B.shape[1] if B.ndim == 2 else -1, 'B')
    Q = as_matrix(Q, n, n, 'Q', symmetric=True)
    Q, L = check_weights(Q, r, rho, L)
    return A, B, Q, L


# ----------------------------------------------------------------------------------------
# Building blocks
# ----------------------------------------------------------------------------------------
def hinf_quadratic_term(B, r: float, rho: float, L=None, *,
                        disturbance_term: Optional[np.ndarray] = None) -> np.ndarray:
    """Quadratic coefficient of the paper's Riccati equation (eq. 54).

    .. math:: S = \\frac{2}{r} B B^T - \\frac{1}{\\rho^2} L L^T

    Parameters
    ----------
    B : (n, m) array_like
        Input matrix.
    r : float
        Control weight (> 0).
    rho : float
        Attenuation level (> 0).
    L : (n, p) array_like, optional
        Disturbance input matrix, identity by default (paper, eq. 55).
    disturbance_term : (n, n) ndarray, optional
        :math:`\\frac{1}{\\rho^2} L L^T` already computed for this ``rho`` and ``L`` (the
        per-tick solver keeps it; ``L`` is then ignored).

    Returns
    -------
    S : (n, n) ndarray
        Symmetric (generally indefinite) matrix.
    """
    B = np.asarray(B, dtype=float)
    if disturbance_term is None:
        n = B.shape[0]
        LLt = np.eye(n) if L is None else np.asarray(L, dtype=float) @ np.asarray(L, dtype=float).T
        disturbance_term = LLt / (rho * rho)
    return (2.0 / r) * (B @ B.T) - disturbance_term


def fro_norm(M: np.ndarray) -> float:
    """Frobenius norm ``sqrt(sum M_ij^2)`` (cheaper than np.linalg.norm for 6 x 6)."""
    return math.sqrt(float(np.vdot(M, M)))


def hinf_are_residual(A, B, Q, r: float, rho: float, P, L=None) -> float:
    """Relative residual of the paper's H-infinity Riccati equation.

    .. math::

        \\frac{\\| A^T P + P A + Q - P S P \\|_F}
              {2\\|A^T P\\|_F + \\|Q\\|_F + \\|P S P\\|_F},
        \\qquad S = \\frac{2}{r} B B^T - \\frac{1}{\\rho^2} L L^T

    Returns
    -------
    float
        Dimensionless residual (0 for an exact solution).
    """
    A, B, Q, L = check_problem(A, B, Q, r, rho, L)
    P = as_matrix(P, A.shape[0], A.shape[0], 'P')
    return residual_parts(A, hinf_quadratic_term(B, r, rho, L), Q, P, fro_norm(Q))[0]


def hinf_gain(B, P, r: float) -> np.ndarray:
    """Feedback gain of eq. (53): :math:`K = \\frac{1}{r} B^T P`, so that :math:`u = -K e`.

    Returns
    -------
    K : (m, n) ndarray
    """
    return (np.asarray(B, dtype=float).T @ np.asarray(P, dtype=float)) / r


_dgesv = _lapack.dgesv
_dgees = _lapack.dgees
_dgeev = _lapack.dgeev
_dsyev = _lapack.dsyev
_dpotrf = _lapack.dpotrf
_vdot = np.vdot
_sqrt = math.sqrt


def residual_parts(A, S, Q, P, qnorm: float) -> Tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """``(relative residual, S P, P S P, A^T P + P A)`` of ``A^T P + P A + Q - P S P = 0``.

    The one residual of the package (see :func:`hinf_are_residual` for the formula);
    ``qnorm = ||Q||_F`` is passed in because it is constant over a solve, and the products are
    returned because the next Newton step and the verification (:func:`verify_raw`) reuse them.
    (``P A`` is taken as ``(A^T P)^T``: ``P`` is symmetric.)
    """
    AtP = A.T @ P
    SP = S @ P
    PSP = P @ SP
    sym_AtP = AtP + AtP.T
    R = sym_AtP + Q - PSP
    # Frobenius norms inline (fro_norm): this runs one to four times per control tick.
    den = 2.0 * _sqrt(_vdot(AtP, AtP)) + qnorm + _sqrt(_vdot(PSP, PSP))
    r_norm = _sqrt(_vdot(R, R))
    return (r_norm / den if den > 0.0 else r_norm), SP, PSP, sym_AtP




def _max_real_eig(M: np.ndarray) -> float:
    wr, wi, _, _, info = _dgeev(M, compute_vl=0, compute_vr=0)
    if info != 0:
        return math.inf
    return float(wr.max())


def verify_raw(A, B, S, Q, r, P, residual_tol, check_stabilizing: bool = True,
               parts=None, trusted_symmetric: bool = False,
               certify: bool = False, K: Optional[np.ndarray] = None) -> RiccatiCheck:
    """Verification core without input checks (see :func:`verify_hinf_solution`).

    ``parts`` are the :func:`residual_parts` of this ``P`` when already known;
    ``trusted_symmetric`` skips the symmetry test for solvers that return an exactly symmetric
    ``P`` by construction; ``K = B^T P / r`` (eq. 53) may be passed in for the certificate.

    ``certify`` first tries to prove each Hurwitz property without an eigenvalue problem, by
    Lyapunov's theorem: for ``P > 0`` (tested just before), ``F`` is Hurwitz if
    :math:`W = -(F^T P + P F)` is positive definite, which one 6 x 6 Cholesky factorization
    decides.  With the products the residual already formed (``A^T P``, ``P S P``):

    * closed loop :math:`A_{cl} = A - \\frac{1}{r} B B^T P`:
      :math:`W_{cl} = 2 r K^T K - (A^T P + P A)` with :math:`K = B^T P / r`, which equals
      :math:`Q + \\rho^{-2} P L L^T P` up to the residual (positive definite for ``Q > 0``);
    * stabilizing solution :math:`F = A - S P`: :math:`W_F = P S P + (P S P)^T - (A^T P + P A)`,
      equal to :math:`Q + P S P` up to the residual.

    A certificate that succeeds proves the property, so the accept decision is that of the
    eigenvalue test; when it fails (e.g. ``Q + P S P`` indefinite at a small ``rho``, or a
    non-stabilizing ARE solution) the eigenvalue test decides, as without ``certify``.  A
    certified property is reported as ``nan`` in ``cl_max_real`` / ``ham_max_real`` (no
    eigenvalue was computed).
    """
    nan = math.nan
    # A finite residual proves P finite (an inf or nan in P reaches A^T P and the residual), so
    # the elementwise test runs only when the residual is unknown or not finite.
    if not ((parts is not None and math.isfinite(parts[0])) or np.isfinite(P).all()):
        return RiccatiCheck(RiccatiStatus.NOT_FINITE, math.inf, nan, nan, nan)
    if not trusted_symmetric and fro_norm(P - P.T) > SYMMETRY_TOL * max(fro_norm(P), 1e-300):
        return RiccatiCheck(RiccatiStatus.NOT_SYMMETRIC, nan, nan, nan, nan)
    w, _, info = _dsyev(P, compute_v=0)
    min_eig = float(w[0]) if info == 0 else nan
    if parts is None:
        parts = residual_parts(A, S, Q, P, fro_norm(Q))
    res, SP, PSP, sym_AtP = parts
    if not (min_eig > 1e-12 * max(float(w[-1]), 0.0)) or min_eig <= 0.0:
        return RiccatiCheck(RiccatiStatus.NOT_POSITIVE_DEFINITE, res, min_eig, nan, nan)
    if not res <= residual_tol:
        return RiccatiCheck(RiccatiStatus.RESIDUAL_TOO_LARGE, res, min_eig, nan, nan)
    if certify and K is None:
        K = (B.T @ P) * (1.0 / r)
    cl = nan
    # Certificates: positive definite <=> the Cholesky factorization exists (info == 0).
    if not (certify and _dpotrf((2.0 * r) * (K.T @ K) - sym_AtP, lower=0, clean=0,
                                overwrite_a=1)[1] == 0):
        cl = _max_real_eig(A - (B @ (B.T @ P)) * (1.0 / r))
        if not cl < 0.0:
            return RiccatiCheck(RiccatiStatus.CLOSED_LOOP_UNSTABLE, res, min_eig, cl, nan)
    if not check_stabilizing:
        return RiccatiCheck(RiccatiStatus.OK, res, min_eig, cl, nan)
    if certify and _dpotrf(PSP + PSP.T - sym_AtP, lower=0, clean=0, overwrite_a=1)[1] == 0:
        return RiccatiCheck(RiccatiStatus.OK, res, min_eig, cl, nan)
    ham = _max_real_eig(A - SP)
    if not ham < 0.0:
        return RiccatiCheck(RiccatiStatus.NOT_STABILIZING, res, min_eig, cl, ham)
    return RiccatiCheck(RiccatiStatus.OK, res, min_eig, cl, ham)


def verify_hinf_solution(A, B, Q, r: float, rho: float, P, L=None,
                         residual_tol: float = RESIDUAL_TOL,
                         check_stabilizing: bool = True) -> RiccatiCheck:
    """Check a candidate solution of the paper's Riccati equation.

    Tests, in order: finite; symmetric (``||P - P^T||_F <= 1e-10 ||P||_F``); positive definite;
    relative residual (:func:`hinf_are_residual`) ``<= residual_tol``; closed loop of eq. (62)
    :math:`A - \\frac{1}{r} B B^T P` Hurwitz; and (``check_stabilizing``) :math:`A - S P`
    Hurwitz, i.e. ``P`` is the *stabilizing* ARE solution.

    Note that with ``P > 0`` and a zero residual the closed-loop test is implied by the
    Lyapunov identity :math:`A_{cl}^T P + P A_{cl} = -Q - \\rho^{-2} P L L^T P`; it is
    checked anyway because the residual is only approximately zero.

    Returns
    -------
    RiccatiCheck
    """
    A, B, Q, L = check_problem(A, B, Q, r, rho, L)
    P = as_matrix(P, A.shape[0], A.shape[0], 'P')
    return verify_raw(A, B, hinf_quadratic_term(B, r, rho, L), Q, r, P, residual_tol,
                       check_stabilizing)
