"""Errors, statuses and tolerances of the H-infinity Riccati equation (:mod:`.hinf_are`).

:class:`RiccatiStatus` says why a candidate ``P`` was accepted or refused (the per-tick solver
reports it and never raises); the exceptions are raised by the checked, one-shot functions.

This module imports only numpy and does no I/O.
"""
from __future__ import annotations

import enum
from typing import NamedTuple

__all__ = [
    'RiccatiError',
    'RiccatiShapeError',
    'RiccatiNoSolutionError',
    'RiccatiConvergenceError',
    'RiccatiStatus',
    'SolveMethod',
    'RiccatiCheck',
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
