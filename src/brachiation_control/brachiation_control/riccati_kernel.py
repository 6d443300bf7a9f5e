"""The per-tick Riccati fast path compiled with numba: Newton-Kleinman, gain and verification in one call.

:func:`nk_fast_path` computes what :meth:`HInfRiccatiSolver._try_newton
<brachiation_control.riccati_solver.HInfRiccatiSolver>` computes on the numpy backend, in the same
order, for the paper's equation

.. math:: A^T P + P A + Q - P S P = 0, \\qquad S = \\frac{2}{r} B B^T - \\frac{1}{\\rho^2} L L^T:

1. Newton-Kleinman from the warm start ``P0`` (:func:`~.hinf_are_solvers.newton_kleinman_raw`):
   while the relative residual (:func:`~.hinf_are.residual_parts`) exceeds ``tol``, solve the
   Lyapunov equation :math:`(A - S P_k)^T X + X (A - S P_k) + Q + P_k S P_k = 0` for the symmetric
   ``X`` in its ``n(n+1)/2`` unknowns (:func:`~.lyapunov.lyap_sym_raw`: the same Kronecker
   operator, assembled by the same two gathers, solved here by LU with partial pivoting, as
   LAPACK's ``dgesv``); stop early when, from the 2nd step, the residual drops less than
   ``min_contraction`` times;
2. the gain :math:`K = B^T P / r` (eq. 53);
3. the verification of :func:`~.hinf_are.verify_raw` with ``certify=True``: finite, symmetric
   (unless trusted), ``P`` positive definite (``min_eig > 1e-12 max_eig``), residual
   ``<= residual_tol``, the closed loop :math:`A - \\frac1r B B^T P` and (``check_stabilizing``)
   :math:`A - S P` Hurwitz -- each first by the Lyapunov certificate (a Cholesky factorization of
   :math:`2 r K^T K - (A^T P + P A)`, resp. :math:`P S P + (P S P)^T - (A^T P + P A)`), else by
   the eigenvalues.

Everything is shape-generic (``n`` states, ``m`` inputs). The ordered-Schur fallback stays on
numpy (:func:`~.hinf_are_solvers.schur_raw`): it runs only when the warm start fails.
``test_kernels`` holds this kernel to the numpy path (1e-12) and to SciPy's CARE.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from brachiation_model.compiled import JIT, chol_lower, matmul as _mm, tmatmul as _tmm

from .riccati_types import RiccatiStatus

__all__ = ['STAGE_ACCEPTED', 'STAGE_NK_FAILED', 'STAGE_REJECTED', 'STATUS', 'nk_fast_path',
           'packed_maps']

STATUS = (RiccatiStatus.OK, RiccatiStatus.SINGULAR, RiccatiStatus.NOT_FINITE,
          RiccatiStatus.NOT_SYMMETRIC,
          RiccatiStatus.NOT_POSITIVE_DEFINITE, RiccatiStatus.RESIDUAL_TOO_LARGE,
          RiccatiStatus.CLOSED_LOOP_UNSTABLE, RiccatiStatus.NOT_STABILIZING)
"""The statuses by the integer code the kernel returns (``STATUS[code]``)."""
_OK, _SINGULAR, _NOT_FINITE, _NOT_SYMMETRIC, _NOT_PD, _RESIDUAL, _CL, _HAM = range(8)
STAGE_ACCEPTED, STAGE_NK_FAILED, STAGE_REJECTED = 0, 1, 2
"""Outcomes: a verified ``P``; Newton-Kleinman failed (a singular Lyapunov operator or a
non-finite iterate); ``P`` rejected by the verification."""
SYMMETRY_TOL = 1e-10     # as riccati_types.SYMMETRY_TOL (imported values are frozen in the kernel)


@njit(**JIT)
def _fro(M):
    """Frobenius norm."""
    s = 0.0
    for v in M.ravel():
        s += v * v
    return math.sqrt(s)


@njit(**JIT)
def _residual_parts(A, S, Q, P, qnorm):
    """``(relative residual, S P, P S P, A^T P + P A)``, as :func:`~.hinf_are.residual_parts`."""
    AtP = _tmm(A, P)
    SP = _mm(S, P)
    PSP = _mm(P, SP)
    sym_AtP = AtP + AtP.T
    R = sym_AtP + Q - PSP
    den = 2.0 * _fro(AtP) + qnorm + _fro(PSP)
    r_norm = _fro(R)
    return (r_norm / den if den > 0.0 else r_norm), SP, PSP, sym_AtP


@njit(**JIT)
def _lu_solve(M, b):
    """Solve ``M x = b`` by LU with partial pivoting (``M``, ``b`` overwritten); ``(x, ok)``,
    ``ok`` False on an exactly zero pivot (LAPACK ``dgesv``'s ``info > 0``)."""
    n = b.shape[0]
    for j in range(n):
        p = j
        big = abs(M[j, j])
        for i in range(j + 1, n):
            if abs(M[i, j]) > big:
                big = abs(M[i, j])
                p = i
        if big == 0.0:
            return b, False
        if p != j:
            for c in range(n):
                M[j, c], M[p, c] = M[p, c], M[j, c]
            b[j], b[p] = b[p], b[j]
        inv = 1.0 / M[j, j]
        for i in range(j + 1, n):
            f = M[i, j] * inv
            if f != 0.0:
                for c in range(j + 1, n):
                    M[i, c] -= f * M[j, c]
                b[i] -= f * b[j]
    for j in range(n - 1, -1, -1):
        s = b[j]
        for c in range(j + 1, n):
            s -= M[j, c] * b[c]
        b[j] = s / M[j, j]
    return b, True


@njit(**JIT)
def _lyap_sym(F, C, gather_a, gather_b, flat_upper, full_from_sym):
    """Symmetric ``X`` with ``F^T X + X F + C = 0`` (:func:`~.lyapunov.lyap_sym_raw`), ``ok``."""
    n = F.shape[0]
    ns = flat_upper.shape[0]
    f = np.zeros(n * n + 1)
    f[:n * n] = F.ravel()
    M = np.empty((ns, ns))
    for j in range(ns):                 # M = (f[ga] + f[gb]).reshape(ns, ns).T
        for i in range(ns):
            q = j * ns + i
            M[i, j] = f[gather_a[q]] + f[gather_b[q]]
    c = C.ravel()
    rhs = np.empty(ns)
    for i in range(ns):
        rhs[i] = -c[flat_upper[i]]
    x, ok = _lu_solve(M, rhs)
    X = np.empty(n * n)
    for i in range(n * n):
        X[i] = x[full_from_sym[i]]
    return X.reshape(n, n), ok


@njit(**JIT)
def _definite(M):
    """Whether the symmetric ``M`` is positive definite (a Cholesky factorization exists)."""
    return chol_lower(M)[1]


@njit(**JIT)
def _max_real_eig(M):
    """Largest real part of the eigenvalues of the real ``M``."""
    return np.linalg.eigvals(M.astype(np.complex128)).real.max()


def packed_maps(maps) -> np.ndarray:
    """The index maps of :class:`~.lyapunov._SymLyapMaps` in one array, as the kernel takes them:
    ``[gather_a, gather_b, flat_upper, full_from_sym]``."""
    return np.concatenate((maps.gather_a, maps.gather_b, maps.flat_upper,
                           maps.full_from_sym)).astype(np.intp)


@njit(**JIT)
def nk_fast_path(A, B, disturbance_term, Q, P0, r, tol, max_iter, min_contraction, qnorm,
                 residual_tol, check_stabilizing, p0_trusted, maps):
    """The fast path of the module docstring.

    ``disturbance_term`` is :math:`\rho^{-2} L L^T`; ``S`` is formed here
    (:func:`~.hinf_are.hinf_quadratic_term`). ``maps`` is :func:`packed_maps` of ``n`` (one
    argument instead of four: each costs the call ~0.1 us).

    Returns
    -------
    (stage, status, P, K, iterations, residual, min_eig, cl_max_real, ham_max_real, S)
        ``stage`` one of ``STAGE_*``; ``status`` an index into :data:`STATUS`; ``P`` and ``K``
        meaningful for ``STAGE_ACCEPTED`` only; the numbers as :class:`RiccatiCheck` (nan when
        not computed).
    """
    nan = math.nan
    n = A.shape[0]
    ns = n * (n + 1) // 2
    gather_a, gather_b = maps[:ns * ns], maps[ns * ns:2 * ns * ns]
    flat_upper, full_from_sym = maps[2 * ns * ns:2 * ns * ns + ns], maps[2 * ns * ns + ns:]
    S = (2.0 / r) * _mm(B, B.T) - disturbance_term
    P = P0
    res, SP, PSP, sym_AtP = _residual_parts(A, S, Q, P, qnorm)
    it = 0
    while res > tol and it < max_iter:
        it += 1
        P, ok = _lyap_sym(A - SP, Q + PSP, gather_a, gather_b, flat_upper, full_from_sym)
        if not ok:
            return STAGE_NK_FAILED, _SINGULAR, P, np.zeros((B.shape[1], B.shape[0])), it, nan, nan, nan, nan, S
        res_prev = res
        res, SP, PSP, sym_AtP = _residual_parts(A, S, Q, P, qnorm)
        if not math.isfinite(res):
            return STAGE_NK_FAILED, _SINGULAR, P, np.zeros((B.shape[1], B.shape[0])), it, nan, nan, nan, nan, S
        if it >= 2 and res > min_contraction * res_prev:
            break
    # not converged to tol (iteration cap, slow contraction): the verification decides
    K = _tmm(B, P) * (1.0 / r)
    # verification (verify_raw, certify=True); a finite residual proves P finite
    if not (math.isfinite(res) or np.isfinite(P).all()):
        return STAGE_REJECTED, _NOT_FINITE, P, K, it, math.inf, nan, nan, nan, S
    if not (it > 0 or p0_trusted) and _fro(P - P.T) > SYMMETRY_TOL * max(_fro(P), 1e-300):
        return STAGE_REJECTED, _NOT_SYMMETRIC, P, K, it, nan, nan, nan, nan, S
    w = np.linalg.eigvalsh(P)
    min_eig = w[0]
    if not (min_eig > 1e-12 * max(w[-1], 0.0)) or min_eig <= 0.0:
        return STAGE_REJECTED, _NOT_PD, P, K, it, res, min_eig, nan, nan, S
    if not res <= residual_tol:
        return STAGE_REJECTED, _RESIDUAL, P, K, it, res, min_eig, nan, nan, S
    cl = nan
    if not _definite((2.0 * r) * _tmm(K, K) - sym_AtP):
        cl = _max_real_eig(A - (B @ (B.T @ P)) * (1.0 / r))
        if not cl < 0.0:
            return STAGE_REJECTED, _CL, P, K, it, res, min_eig, cl, nan, S
    if not check_stabilizing or _definite(PSP + PSP.T - sym_AtP):
        return STAGE_ACCEPTED, _OK, P, K, it, res, min_eig, cl, nan, S
    ham = _max_real_eig(A - SP)
    if not ham < 0.0:
        return STAGE_REJECTED, _HAM, P, K, it, res, min_eig, cl, ham, S
    return STAGE_ACCEPTED, _OK, P, K, it, res, min_eig, cl, ham, S
