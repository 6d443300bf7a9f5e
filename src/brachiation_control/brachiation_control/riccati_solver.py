"""The per-tick Riccati solver of the H-infinity controller: fast path, fallback, never raises.

Every control tick solves the paper's Riccati equation (eqs. 54/61, see
:mod:`brachiation_control.hinf_are`)

.. math:: A^T P + P A + Q - P \\left(\\frac{2}{r} B B^T - \\frac{1}{\\rho^2} L L^T\\right) P = 0

for the linearization ``(A, B)`` of that tick (eqs. 20-22).  :class:`HInfRiccatiSolver` tries
Newton-Kleinman warm-started from the previous tick's solution (2 iterations while the robot moves,
0 at rest), falls back to the ordered Schur method, and verifies whatever it returns
(:func:`~brachiation_control.hinf_are.verify_hinf_solution`).  Failures come back as a
:class:`RiccatiResult` with ``ok=False`` and a typed
:class:`~brachiation_control.riccati_types.RiccatiStatus`.

This module imports only numpy and scipy and does no I/O.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Optional

import numpy as np

from brachiation_model import kernels as _kernels

from .hinf_are import check_weights, fro_norm, hinf_quadratic_term, verify_raw
from .hinf_are_solvers import newton_kleinman_raw, schur_raw
from .riccati_types import (NK_MAX_ITER, NK_MIN_CONTRACTION, NK_TOL, RESIDUAL_TOL,
                            RiccatiCheck, RiccatiNoSolutionError, RiccatiShapeError,
                            RiccatiStatus, SolveMethod)
from .lyapunov import sym_lyap_maps

__all__ = ['RiccatiResult', 'HInfRiccatiSolver', 'solve_hinf_are']


class RiccatiResult(NamedTuple):
    """Outcome of one :meth:`HInfRiccatiSolver.solve` call.

    An immutable record: a ``NamedTuple``, built every tick, about three times
    cheaper to build than a frozen dataclass.

    Attributes
    ----------
    P : ndarray or None
        Accepted solution (``None`` when ``ok`` is False).
    ok : bool
        True when ``P`` passed every check of :func:`verify_hinf_solution`.
    status : RiccatiStatus
        ``OK`` or the reason of failure.
    reason : str
        Human-readable explanation (empty when ok).
    method : SolveMethod
        Algorithm that produced ``P``.
    iterations : int
        Newton-Kleinman iterations spent (0 when only Schur ran).
    fallback : bool
        True when the fast path failed and the Schur solver was used.
    residual, min_eig, cl_max_real, ham_max_real : float
        Verification numbers of the returned (or last rejected) candidate.
    rho : float
        Attenuation level used.
    K : ndarray (m, n) or None
        Gain of eq. (53), :math:`K = \\frac{1}{r} B^T P`, of the accepted ``P`` (read-only;
        ``None`` when ``ok`` is False).
    """

    P: Optional[np.ndarray]
    ok: bool
    status: RiccatiStatus
    reason: str
    method: SolveMethod
    iterations: int
    fallback: bool
    residual: float
    min_eig: float
    cl_max_real: float
    ham_max_real: float
    rho: float
    K: Optional[np.ndarray] = None


# ----------------------------------------------------------------------------------------
# The controller-side solver: fast path + fallback, never raises
# ----------------------------------------------------------------------------------------
class HInfRiccatiSolver:
    """Repeated solution of the paper's Riccati equation, one call per control tick.

    .. math:: A^T P + P A + Q - P \\left(\\frac{2}{r} B B^T - \\frac{1}{\\rho^2} L L^T\\right) P = 0

    :meth:`solve` tries Newton-Kleinman warm-started from the last accepted solution (fast
    path), falls back to the ordered Schur method, and verifies whatever it returns.  It never
    raises for numerical trouble: a failure is a :class:`RiccatiResult` with ``ok=False``.

    Parameters
    ----------
    Q : (n, n) array_like
        State weight, symmetric positive semi-definite.
    r : float
        Control weight (> 0).
    rho : float
        Default attenuation level (> 0).
    L : (n, p) array_like, optional
        Disturbance input matrix (identity by default).
    nk_tol, nk_max_iter : float, int
        Newton-Kleinman stopping tolerance (relative residual) and iteration cap.
    residual_tol : float
        Acceptance threshold of the verification.
    check_stabilizing : bool
        Also require ``A - S P`` Hurwitz (one extra 6 x 6 eigenvalue computation).
    warm_start : bool
        Use the fast path (False: Schur every call).
    stability_margin : float
        ``alpha >= 0`` [1/s]: solve for ``A + alpha I`` instead of ``A`` (the prescribed degree
        of stability of Anderson & Moore, *Optimal Control*, Sec. 3.5). The accepted ``P`` then
        certifies ``(A - B K)^T P + P (A - B K) <= -Q - 2 alpha P``: every closed-loop mode decays
        at least as ``exp(-alpha t)``. 0 (default): the paper's equation, unchanged.

    Raises
    ------
    RiccatiShapeError
        Invalid constructor arguments (the only exception this class raises).
    """

    def __init__(self, Q, r: float, rho: float, L=None, *, nk_tol: float = NK_TOL,
                 nk_max_iter: int = NK_MAX_ITER, residual_tol: float = RESIDUAL_TOL,
                 check_stabilizing: bool = True, warm_start: bool = True,
                 stability_margin: float = 0.0):
        self._Q, L_checked = check_weights(Q, r, rho, L)
        n = self._Q.shape[0]
        if not (math.isfinite(stability_margin) and stability_margin >= 0.0):
            raise RiccatiShapeError(f'stability_margin must be finite and >= 0, got '
                                    f'{stability_margin!r}')
        # alpha I added to every A (None: alpha = 0, the paper's equation untouched)
        self._shift = float(stability_margin) * np.eye(n) if stability_margin > 0.0 else None
        self._L = None if L is None else L_checked    # None: L = I (the paper, eq. 55)
        self._n = n
        self._r = float(r)
        self._inv_r = 1.0 / self._r
        self._rho = float(rho)
        # (1/rho^2) L L^T of the configured rho: constant part of every tick's S
        self._disturbance_term = (np.eye(n) if L is None else L_checked @ L_checked.T) / (
            self._rho * self._rho)
        self._nk_tol = float(nk_tol)
        self._nk_max_iter = int(nk_max_iter)
        self._residual_tol = float(residual_tol)
        self._check_stabilizing = bool(check_stabilizing)
        self._warm_start = bool(warm_start)
        self._maps = sym_lyap_maps(n)
        self._qnorm = fro_norm(self._Q)       # constant term of every residual
        self._P_last: Optional[np.ndarray] = None
        # the compiled fast path (brachiation_model.kernels: the backend when built), or None
        self._kernel = None
        if _kernels.is_compiled():
            from . import riccati_kernel
            self._kernel = riccati_kernel
            self._kernel_maps = riccati_kernel.packed_maps(self._maps)
            _warm_up(self)

    @property
    def n(self) -> int:
        return self._n

    @property
    def r(self) -> float:
        return self._r

    @property
    def rho(self) -> float:
        return self._rho

    @property
    def Q(self) -> np.ndarray:
        return self._Q.copy()

    @property
    def P_last(self) -> Optional[np.ndarray]:
        """Last accepted solution (warm start of the next call), or None."""
        return None if self._P_last is None else self._P_last.copy()

    def reset(self) -> None:
        """Forget the warm start (next call uses the Schur method)."""
        self._P_last = None

    @staticmethod
    def _result(P, status, reason, method, iters, fallback, chk, rho, K=None) -> RiccatiResult:
        """Assemble a result; ``P`` and ``K`` are kept only when ``status`` is OK."""
        ok = status is RiccatiStatus.OK
        if chk is None:
            nums = (math.nan, math.nan, math.nan, math.nan)
        else:
            nums = (chk.residual, chk.min_eig, chk.cl_max_real, chk.ham_max_real)
        if ok:
            K.setflags(write=False)
        return RiccatiResult(P=P if ok else None, ok=ok, status=status, reason=reason,
                             method=method, iterations=iters, fallback=fallback,
                             residual=nums[0], min_eig=nums[1], cl_max_real=nums[2],
                             ham_max_real=nums[3], rho=rho, K=K if ok else None)

    def _quadratic_term(self, B: np.ndarray, rho: float) -> np.ndarray:
        """``S`` of eq. 54 at ``rho`` (the configured rho's disturbance term is kept)."""
        return hinf_quadratic_term(
            B, self._r, rho, self._L,
            disturbance_term=self._disturbance_term if rho == self._rho else None)

    def _shape_problem(self, A: np.ndarray, B: np.ndarray, rho: float) -> str:
        """What is wrong with the shapes of ``A``, ``B`` or with ``rho`` ('' when nothing)."""
        n = self._n
        if A.shape != (n, n) or B.ndim != 2 or B.shape[0] != n:
            return f'bad shapes A {A.shape}, B {B.shape}'
        if not (rho > 0.0 and math.isfinite(rho)):
            return f'rho={rho!r} invalid'
        return ''

    def _try_newton_compiled(self, A, B, rho, P0):
        """:meth:`_try_newton` on the compiled kernel (:mod:`.riccati_kernel`), which also forms
        ``S``: ``(P or None, K, iterations, check or None, reason when rejected, S)``."""
        kernel = self._kernel
        trusted = P0 is self._P_last
        P0 = np.asarray(P0, dtype=float)
        disturbance_term = self._disturbance_term if rho == self._rho else (
            (np.eye(self._n) if self._L is None else self._L @ self._L.T) / (rho * rho))
        stage, code, P, K, iters, res, min_eig, cl, ham, S = kernel.nk_fast_path(
            A, B, disturbance_term, self._Q, P0, self._r, self._nk_tol, self._nk_max_iter,
            NK_MIN_CONTRACTION, self._qnorm, self._residual_tol, self._check_stabilizing,
            trusted, self._kernel_maps)
        status = kernel.STATUS[code]
        if stage == kernel.STAGE_NK_FAILED:
            return None, None, iters, None, f'Newton-Kleinman failed ({status.value}); ', S
        chk = RiccatiCheck(status, res, min_eig, cl, ham)
        if stage == kernel.STAGE_REJECTED:
            return None, None, iters, chk, f'Newton-Kleinman rejected ({status.value}); ', S
        return P, K, iters, chk, '', S

    def _try_newton(self, A, B, S, P0):
        """Fast path: (P or None, K, iterations, check or None, reason when rejected)."""
        P, iters, parts, status = newton_kleinman_raw(
            A, S, self._Q, np.asarray(P0, dtype=float), self._nk_tol, self._nk_max_iter,
            self._maps, NK_MIN_CONTRACTION, self._qnorm)
        if P is None:
            return None, None, iters, None, f'Newton-Kleinman failed ({status.value}); '
        K = (B.T @ P) * self._inv_r
        # Exactly symmetric by construction: the output of a Lyapunov solve, or the stored
        # warm start (an accepted solution).  A caller's P0 is tested.
        trusted = iters > 0 or P0 is self._P_last
        chk = verify_raw(A, B, S, self._Q, self._r, P, self._residual_tol,
                         self._check_stabilizing, parts, trusted, certify=True, K=K)
        if not chk.ok:
            return None, None, iters, chk, f'Newton-Kleinman rejected ({chk.status.value}); '
        return P, K, iters, chk, ''

    def solve(self, A, B, P0=None, rho: Optional[float] = None, store: bool = True,
              fast: bool = True) -> RiccatiResult:
        """Solve for the linearization ``(A, B)`` (``A + alpha I`` with a stability margin);
        never raises.

        Parameters
        ----------
        A : (n, n) ndarray
        B : (n, m) ndarray
        P0 : (n, n) ndarray, optional
            Warm start; defaults to the last accepted solution.
        rho : float, optional
            Attenuation level for this call (defaults to the constructor's).
        store : bool
            Keep an accepted solution as the next warm start.
        fast : bool
            Try the Newton-Kleinman fast path first (False: Schur only, e.g. for a retry at a
            different rho, where the warm start is a poor guess).

        Returns
        -------
        RiccatiResult
        """
        rho = self._rho if rho is None else float(rho)
        none = SolveMethod.NONE
        try:
            A = np.asarray(A, dtype=float)
            B = np.asarray(B, dtype=float)
            if self._shift is not None and A.shape == self._shift.shape:
                A = A + self._shift
            problem = self._shape_problem(A, B, rho)
            if problem:
                return self._result(None, RiccatiStatus.INVALID_INPUT, problem, none, 0, False,
                                    None, rho)
            if not fast:
                P0 = None
            elif P0 is None and self._warm_start:
                P0 = self._P_last
            iters, nk_reason, S = 0, '', None
            if P0 is not None and self._kernel is not None:
                P, K, iters, chk, nk_reason, S = self._try_newton_compiled(A, B, rho, P0)
            elif P0 is not None:
                S = self._quadratic_term(B, rho)
                P, K, iters, chk, nk_reason = self._try_newton(A, B, S, P0)
            if P0 is not None:
                if P is not None:
                    if store:
                        self._P_last = P
                    return self._result(P, RiccatiStatus.OK, '', SolveMethod.NEWTON_KLEINMAN,
                                        iters, False, chk, rho, K)
            # Finiteness of A and B is tested only here, off the fast path: with a non-finite A
            # or B the warm start's residual is not finite (every entry of A or B meets a
            # positive diagonal entry of P), so the fast path has rejected it.
            if not (np.isfinite(A).all() and np.isfinite(B).all()):
                return self._result(None, RiccatiStatus.INVALID_INPUT, 'A or B not finite',
                                    none, 0, False, None, rho)
            fallback = P0 is not None
            if S is None:
                S = self._quadratic_term(B, rho)
            P, status, reason = schur_raw(A, S, self._Q)
            if P is None:
                return self._result(None, status, nk_reason + 'Schur: ' + reason,
                                    SolveMethod.SCHUR, iters, fallback, None, rho)
            K = (B.T @ P) * self._inv_r
            chk = verify_raw(A, B, S, self._Q, self._r, P, self._residual_tol,
                             self._check_stabilizing, certify=True, K=K)
            if not chk.ok:
                reason = nk_reason + f'Schur solution rejected ({chk.status.value})'
                return self._result(None, chk.status, reason, SolveMethod.SCHUR, iters, fallback,
                                    chk, rho)
            if store:
                self._P_last = P
            return self._result(P, RiccatiStatus.OK, nk_reason.rstrip('; '), SolveMethod.SCHUR,
                                iters, fallback, chk, rho, K)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError, ZeroDivisionError) as exc:
            # LAPACK wrappers may raise on pathological input; the tick must not.
            return self._result(None, RiccatiStatus.SOLVER_FAILED, f'{type(exc).__name__}: {exc}',
                                none, 0, False, None, rho)


_WARM = []


def _warm_up(solver: HInfRiccatiSolver) -> None:
    """Load (or compile) the compiled fast path once per process, at the first solver's
    construction instead of its first tick: two solves of a copy (Schur, then the fast path)."""
    if _WARM:
        return
    _WARM.append(True)
    n = solver.n
    A = -np.eye(n) + np.diag(np.ones(n - 1), 1)
    B = np.ones((n, 1))
    copy = HInfRiccatiSolver(solver._Q, solver._r, 10.0 * solver._rho, solver._L)
    copy.solve(A, B)
    copy.solve(A, B)


def solve_hinf_are(A, B, Q, r: float, rho: float, L=None, P0=None) -> np.ndarray:
    """Solve the paper's Riccati equation: Newton-Kleinman from ``P0`` if given, else Schur.

    Convenience wrapper that raises (the controller uses :class:`HInfRiccatiSolver`, which
    does not).  See :func:`~brachiation_control.hinf_are_solvers.solve_hinf_are_schur` for the equation.

    Raises
    ------
    RiccatiNoSolutionError
    """
    solver = HInfRiccatiSolver(Q, r, rho, L)
    res = solver.solve(A, B, P0=P0)
    if not res.ok:
        raise RiccatiNoSolutionError(res.reason, res.status)
    return res.P

