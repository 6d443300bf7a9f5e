"""Solvers of the paper's H-infinity Riccati equation (:mod:`.hinf_are`) and its attenuation level.

* :func:`newton_kleinman` -- Newton's method on the Riccati operator, one Lyapunov solve per
  iteration (:func:`~brachiation_control.lyapunov.solve_lyapunov_sym`);
* :func:`solve_hinf_are_schur` -- ordered real Schur decomposition of the Hamiltonian
  :math:`H = [[A, -S], [-Q, -A^T]]`, polished by Newton steps;
* :func:`solve_hinf_are_scipy` -- ``scipy.linalg.solve_continuous_are`` on the same equation;
* :func:`is_feasible`, :func:`rho_min` -- the attenuation level (the paper's "smallest rho for
  which an acceptable solution can be obtained").

The per-tick solver that combines these (never raising) is
:class:`brachiation_control.riccati_solver.HInfRiccatiSolver`.  The ``*_raw`` functions skip
input checks for that caller.

This module imports only numpy and scipy and does no I/O.
"""
from __future__ import annotations

import math
from typing import Optional, Tuple

import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack as _lapack

from .hinf_are import (as_matrix, check_problem, fro_norm, hinf_quadratic_term, residual_parts,
                       verify_raw)
from .lyapunov import lyap_sym_raw, sym_lyap_maps
from .riccati_types import (IMAG_AXIS_TOL, NK_MAX_ITER, NK_TOL, RESIDUAL_TOL,
                            SCHUR_REFINE_STEPS, RiccatiConvergenceError, RiccatiNoSolutionError,
                            RiccatiShapeError, RiccatiStatus)

__all__ = [
    'newton_kleinman',
    'solve_hinf_are_schur',
    'solve_hinf_are_scipy',
    'is_feasible',
    'rho_min',
]

_dgesv = _lapack.dgesv
_dgees = _lapack.dgees


def newton_kleinman_raw(A, S, Q, P0, tol, max_iter, maps, min_contraction: Optional[float] = None,
                        qnorm: Optional[float] = None):
    """Newton-Kleinman core without input checks.

    Returns ``(P, iterations, parts, status)`` with ``parts`` the :func:`residual_parts` of the
    returned ``P`` (``None`` with status SINGULAR when a Lyapunov solve failed or produced a
    non-finite ``P``: the residual of a non-finite ``P`` is not finite).
    ``min_contraction``: stop early (NOT_CONVERGED) when, from the 2nd step on, the residual
    shrinks by less than this factor -- the warm start is outside the quadratic regime and the
    Schur fallback is cheaper than more Newton steps.  ``qnorm = ||Q||_F`` may be passed in.
    """
    P = P0
    if qnorm is None:
        qnorm = fro_norm(Q)
    parts = residual_parts(A, S, Q, P, qnorm)
    res = parts[0]
    it = 0
    while res > tol and it < max_iter:
        it += 1
        P = lyap_sym_raw(A - parts[1], Q + parts[2], maps)
        if P is None:
            return None, it, None, RiccatiStatus.SINGULAR
        res_prev = res
        parts = residual_parts(A, S, Q, P, qnorm)
        res = parts[0]
        if not math.isfinite(res):
            return None, it, None, RiccatiStatus.SINGULAR
        if min_contraction is not None and it >= 2 and res > min_contraction * res_prev:
            break           # not in the quadratic regime: give up early (-> Schur fallback)
    return P, it, parts, (RiccatiStatus.OK if res <= tol else RiccatiStatus.NOT_CONVERGED)


def newton_kleinman(A, S, Q, P0, tol: float = NK_TOL,
                    max_iter: int = NK_MAX_ITER) -> Tuple[np.ndarray, int]:
    """Newton-Kleinman iteration for :math:`A^T P + P A + Q - P S P = 0`.

    Each iteration solves the Lyapunov equation

    .. math:: (A - S P_k)^T P_{k+1} + P_{k+1} (A - S P_k) + Q + P_k S P_k = 0

    which is Newton's method on the Riccati operator (quadratic convergence near the
    stabilizing solution; ``S`` may be indefinite as in the H-infinity case).

    Parameters
    ----------
    A, S, Q : (n, n) array_like
        ``S`` and ``Q`` symmetric.
    P0 : (n, n) array_like
        Initial guess, e.g. the previous tick's solution (warm start).
    tol : float
        Stop when the relative residual is below ``tol``.
    max_iter : int
        Maximum number of Lyapunov solves.

    Returns
    -------
    P : (n, n) ndarray
    iterations : int
        Number of Lyapunov solves performed.

    Raises
    ------
    RiccatiConvergenceError
        Not converged in ``max_iter`` iterations or singular Lyapunov operator.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    A = as_matrix(A, n, n, 'A')
    S = as_matrix(S, n, n, 'S', symmetric=True)
    Q = as_matrix(Q, n, n, 'Q', symmetric=True)
    P0 = as_matrix(P0, n, n, 'P0')
    P, it, parts, status = newton_kleinman_raw(A, S, Q, P0, tol, max_iter, sym_lyap_maps(n))
    if status is not RiccatiStatus.OK:
        res = math.inf if parts is None else parts[0]
        raise RiccatiConvergenceError(
            f'Newton-Kleinman failed after {it} iterations ({status.value}, residual {res:.3g})')
    return 0.5 * (P + P.T), it


def schur_raw(A, S, Q) -> Tuple[Optional[np.ndarray], RiccatiStatus, str]:
    """Ordered-Schur solve of ``A^T P + P A + Q - P S P = 0``; no input checks."""
    n = A.shape[0]
    H = np.empty((2 * n, 2 * n))
    H[:n, :n] = A
    H[:n, n:] = -S
    H[n:, :n] = -Q
    H[n:, n:] = -A.T
    T, sdim, wr, wi, Z, _, info = _dgees(lambda re, im: re < 0.0, H, compute_v=1, sort_t=1)
    if info < 0 or 0 < info <= 2 * n + 1:   # 2n+2: reordering roundoff, caught by the sdim test
        return None, RiccatiStatus.SOLVER_FAILED, f'dgees info={info}'
    hnorm = fro_norm(H)
    if np.min(np.abs(wr)) <= IMAG_AXIS_TOL * max(hnorm, 1.0):
        return None, RiccatiStatus.IMAGINARY_AXIS_EIGENVALUES, \
            'Hamiltonian has eigenvalues on the imaginary axis (rho at or below rho_min?)'
    if sdim != n:
        return (None, RiccatiStatus.SOLVER_FAILED,
                f'{sdim} stable Hamiltonian eigenvalues, expected {n}')
    U11 = Z[:n, :n]
    U21 = Z[n:, :n]
    # P = U21 U11^{-1}  <=>  U11^T P^T = U21^T
    lu, piv, X, info = _dgesv(U11.T.copy(), U21.T.copy())
    if info != 0:
        return None, RiccatiStatus.SINGULAR, 'U11 is singular (no stabilizing solution)'
    rcond_est = np.min(np.abs(np.diag(lu))) / max(np.max(np.abs(np.diag(lu))), 1e-300)
    if rcond_est < 1e-14:
        return None, RiccatiStatus.SINGULAR, 'U11 is numerically singular'
    P = 0.5 * (X.T + X)
    # Newton refinement: U21 U11^{-1} loses digits when P spans many decades (large Q, small r);
    # one or two Newton-Kleinman steps from the Schur estimate restore full accuracy.
    P_ref, _, _, status = newton_kleinman_raw(A, S, Q, P, NK_TOL, SCHUR_REFINE_STEPS,
                                              sym_lyap_maps(n))
    if P_ref is not None and status is RiccatiStatus.OK:
        P = P_ref
    return P, RiccatiStatus.OK, ''


def solve_hinf_are_schur(A, B, Q, r: float, rho: float, L=None) -> np.ndarray:
    """Stabilizing solution of the paper's Riccati equation by the ordered Schur method.

    Solves

    .. math:: A^T P + P A + Q - P \\left(\\frac{2}{r} B B^T - \\frac{1}{\\rho^2} L L^T\\right) P = 0

    from the stable invariant subspace ``[U11; U21]`` of the Hamiltonian
    ``H = [[A, -S], [-Q, -A^T]]``: ``P = U21 U11^{-1}`` (Laub's method).  The result is
    verified with :func:`verify_hinf_solution`.

    Returns
    -------
    P : (n, n) ndarray
        Symmetric positive definite stabilizing solution.

    Raises
    ------
    RiccatiShapeError
        Bad inputs.
    RiccatiNoSolutionError
        No stabilizing positive definite solution (e.g. rho <= rho_min); ``.status`` tells why.
    """
    A, B, Q, L = check_problem(A, B, Q, r, rho, L)
    S = hinf_quadratic_term(B, r, rho, L)
    P, status, reason = schur_raw(A, S, Q)
    if P is None:
        raise RiccatiNoSolutionError(reason, status)
    chk = verify_raw(A, B, S, Q, r, P, RESIDUAL_TOL)
    if not chk.ok:
        raise RiccatiNoSolutionError(
            f'Schur solution rejected: {chk.status.value} '
            f'(residual {chk.residual:.3g}, min eig {chk.min_eig:.3g})', chk.status)
    return P


def solve_hinf_are_scipy(A, B, Q, r: float, rho: float, L=None) -> np.ndarray:
    """The same equation through ``scipy.linalg.solve_continuous_are`` (baseline/reference).

    Uses the augmented-input identity

    .. math::

        B_a = [B, L], \\quad R_a = \\mathrm{diag}\\left(\\frac{r}{2} I_m, -\\rho^2 I_p\\right)
        \\;\\Rightarrow\\; B_a R_a^{-1} B_a^T = \\frac{2}{r} B B^T - \\frac{1}{\\rho^2} L L^T .

    Raises
    ------
    RiccatiNoSolutionError
        SciPy failed or the result did not pass :func:`verify_hinf_solution`.
    """
    A, B, Q, L = check_problem(A, B, Q, r, rho, L)
    m, p = B.shape[1], L.shape[1]
    Ba = np.hstack([B, L])
    Ra = np.diag(np.concatenate([np.full(m, r / 2.0), np.full(p, -rho * rho)]))
    try:
        P = sla.solve_continuous_are(A, Ba, Q, Ra)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise RiccatiNoSolutionError(f'scipy solve_continuous_are failed: {exc}',
                                     RiccatiStatus.SOLVER_FAILED) from exc
    P = 0.5 * (P + P.T)
    chk = verify_raw(A, B, hinf_quadratic_term(B, r, rho, L), Q, r, P, RESIDUAL_TOL)
    if not chk.ok:
        raise RiccatiNoSolutionError(f'scipy solution rejected: {chk.status.value}', chk.status)
    return P


# ----------------------------------------------------------------------------------------
# Attenuation level
# ----------------------------------------------------------------------------------------
def is_feasible(A, B, Q, r: float, rho: float, L=None) -> bool:
    """True when a verified stabilizing positive definite solution exists at ``rho``."""
    A, B, Q, L = check_problem(A, B, Q, r, rho, L)
    S = hinf_quadratic_term(B, r, rho, L)
    P, status, _ = schur_raw(A, S, Q)
    if P is None:
        return False
    return verify_raw(A, B, S, Q, r, P, RESIDUAL_TOL).ok


def rho_min(A, B, Q, r: float, L=None, rho_lo: float = 1e-6, rho_hi: float = 1e6,
            rtol: float = 1e-4, max_iter: int = 200) -> float:
    """Smallest attenuation level with a stabilizing positive definite solution (bisection).

    Finds :math:`\\rho_{min} = \\inf\\{\\rho : \\exists P = P^T \\succ 0` stabilizing solution of
    :math:`A^T P + P A + Q - P(\\frac{2}{r} B B^T - \\frac{1}{\\rho^2} L L^T) P = 0\\}`
    by geometric bisection on ``[rho_lo, rho_hi]`` (feasibility is monotone in rho: the set of
    feasible levels is an interval ``(rho_min, inf)``).  The returned value is the upper end of
    the final bracket, so it is feasible; ``rho_min * (1 - rtol)`` is not (unless it hits
    ``rho_lo``, in which case ``rho_lo`` is returned as ``rho_min`` is below the search range).

    Returns
    -------
    float
        Feasible upper bound of rho_min within relative tolerance ``rtol``.

    Raises
    ------
    RiccatiNoSolutionError
        Not even ``rho_hi`` is feasible (e.g. ``(A, B)`` not stabilizable).
    """
    A, B, Q, L = check_problem(A, B, Q, r, rho_hi, L)
    if not (0.0 < rho_lo < rho_hi):
        raise RiccatiShapeError('need 0 < rho_lo < rho_hi')
    if not is_feasible(A, B, Q, r, rho_hi, L):
        raise RiccatiNoSolutionError(
            f'no stabilizing positive definite solution even at rho={rho_hi:g}',
                                     RiccatiStatus.NOT_STABILIZING)
    if is_feasible(A, B, Q, r, rho_lo, L):
        return rho_lo
    lo, hi = rho_lo, rho_hi
    for _ in range(max_iter):
        if hi / lo - 1.0 <= rtol:
            break
        mid = math.sqrt(lo * hi)
        if is_feasible(A, B, Q, r, mid, L):
            hi = mid
        else:
            lo = mid
    return hi
