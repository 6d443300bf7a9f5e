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

Contents:

* :func:`hinf_quadratic_term`, :func:`hinf_are_residual`, :func:`hinf_gain` (eq. 53);
* :func:`newton_kleinman` -- Newton's method on the Riccati operator, one Lyapunov solve per
  iteration (:func:`~brachiation_control.lyapunov.solve_lyapunov_sym`);
* :func:`solve_hinf_are_schur` -- ordered real Schur decomposition of the Hamiltonian
  :math:`H = [[A, -S], [-Q, -A^T]]`, polished by Newton steps;
* :func:`verify_hinf_solution` -- symmetric, positive definite, residual, closed loop of eq. (62)
  and ``A - S P`` Hurwitz (the stabilizing solution);
* :func:`is_feasible`, :func:`rho_min` -- the attenuation level (the paper's "smallest rho for
  which an acceptable solution can be obtained");
* the error, status and check types.

The per-tick solver that combines these (never raising) is
:class:`brachiation_control.riccati_solver.HInfRiccatiSolver`.  The ``*_raw`` functions skip
input checks for that caller.

This module imports only numpy and scipy and does no I/O.
"""
from __future__ import annotations

import enum
import functools
import math
from typing import NamedTuple, Optional, Tuple

import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack as _lapack

from .lyapunov import check_matrix, lyap_sym_raw, sym_lyap_maps

__all__ = [
    'RiccatiError',
    'RiccatiShapeError',
    'RiccatiNoSolutionError',
    'RiccatiConvergenceError',
    'RiccatiStatus',
    'SolveMethod',
    'RiccatiCheck',
    'hinf_quadratic_term',
    'hinf_are_residual',
    'hinf_gain',
    'newton_kleinman',
    'solve_hinf_are_schur',
    'solve_hinf_are_scipy',
    'verify_hinf_solution',
    'is_feasible',
    'rho_min',
]


# Default acceptance tolerances (dimensionless).
RESIDUAL_TOL = 1e-8        # relative residual accepted by verify_hinf_solution
SYMMETRY_TOL = 1e-10       # ||P - P^T||_F / ||P||_F
NK_TOL = 1e-10             # relative residual at which Newton-Kleinman stops (accept: 1e-8)
NK_MAX_ITER = 8            # Newton-Kleinman iterations before giving up (-> Schur fallback)
NK_MIN_CONTRACTION = 0.1   # per-tick solver: from the 2nd Newton step the residual must drop 10x
SCHUR_REFINE_STEPS = 3     # Newton steps polishing a Schur solution
IMAG_AXIS_TOL = 1e-9       # |Re(lambda)| / ||H||_F below which an eigenvalue is on the axis


# ----------------------------------------------------------------------------------------
# Errors and result types
# ----------------------------------------------------------------------------------------
class RiccatiError(ArithmeticError):
    """Base class: a Riccati/Lyapunov equation could not be solved or verified."""


class RiccatiShapeError(ValueError):
    """Matrix arguments have inconsistent shapes, are not finite or not symmetric."""


class RiccatiNoSolutionError(RiccatiError):
    """No stabilizing positive definite solution exists (or it failed verification)."""

    def __init__(self, message: str, status: 'RiccatiStatus' = None):
        super().__init__(message)
        self.status = status if status is not None else RiccatiStatus.SOLVER_FAILED


class RiccatiConvergenceError(RiccatiError):
    """An iterative solver (Newton-Kleinman) did not converge."""


class RiccatiStatus(str, enum.Enum):
    """Outcome of a solve/verification (string-valued so it logs and serializes cleanly)."""

    OK = 'ok'
    INVALID_INPUT = 'invalid_input'                  # non-finite A/B, wrong shapes
    NOT_FINITE = 'not_finite'                        # P contains inf/nan
    NOT_SYMMETRIC = 'not_symmetric'
    NOT_POSITIVE_DEFINITE = 'not_positive_definite'
    RESIDUAL_TOO_LARGE = 'residual_too_large'
    NOT_STABILIZING = 'not_stabilizing'              # A - S P not Hurwitz
    CLOSED_LOOP_UNSTABLE = 'closed_loop_unstable'    # A - (1/r) B B^T P not Hurwitz
    IMAGINARY_AXIS_EIGENVALUES = 'imaginary_axis_eigenvalues'  # Hamiltonian, rho <= rho_min
    SINGULAR = 'singular'                            # U11 or Lyapunov operator singular
    NOT_CONVERGED = 'not_converged'                  # Newton-Kleinman iteration limit
    SOLVER_FAILED = 'solver_failed'                  # LAPACK error code


class SolveMethod(str, enum.Enum):
    """Which algorithm produced the accepted solution."""

    NEWTON_KLEINMAN = 'newton_kleinman'
    SCHUR = 'schur'
    NONE = 'none'


class RiccatiCheck(NamedTuple):
    """Verification summary of a candidate solution (see :func:`verify_hinf_solution`).

    An immutable record: a ``NamedTuple``, built by every verification, about three times
    cheaper to build than a frozen dataclass.

    Attributes
    ----------
    status : RiccatiStatus
        ``OK`` or the first failed test.
    residual : float
        Relative residual ``||A^T P + P A + Q - P S P||_F``
        ``/ (2||A^T P||_F + ||Q||_F + ||P S P||_F)``.
    min_eig : float
        Smallest eigenvalue of ``P`` (``nan`` when not computed).
    cl_max_real : float
        Largest real part of the eigenvalues of ``A - (1/r) B B^T P`` (closed loop, eq. 62);
        ``nan`` when not computed (not reached, or proved Hurwitz by a Lyapunov certificate,
        see :func:`verify_raw`).
    ham_max_real : float
        Largest real part of the eigenvalues of ``A - S P`` (stabilizing-solution test);
        ``nan`` when not computed, as for ``cl_max_real``.
    """

    status: RiccatiStatus
    residual: float
    min_eig: float
    cl_max_real: float
    ham_max_real: float

    @property
    def ok(self) -> bool:
        return self.status is RiccatiStatus.OK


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
