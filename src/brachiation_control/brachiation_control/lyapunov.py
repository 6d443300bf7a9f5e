"""Symmetric continuous Lyapunov equation, the kernel of every Newton step of the Riccati solver.

Each Newton-Kleinman step for the paper's Riccati equation (eqs. 54/61, see
:mod:`brachiation_control.hinf_are`) is one Lyapunov equation

.. math:: F^T X + X F + C = 0, \\qquad F = A - S P_k,\\; C = Q + P_k S P_k,

whose solution is symmetric when ``C`` is.  :func:`solve_lyapunov_sym` solves it in the Kronecker
form restricted to the ``n(n+1)/2`` independent entries of ``X`` (21 unknowns for n = 6); the
operator is assembled from ``F`` by one constant 0/1 matrix (:class:`_SymLyapMaps`).

This module imports only numpy and scipy and does no I/O.
"""
from __future__ import annotations

from typing import Optional

import numpy as np
from scipy.linalg import lapack as _lapack

__all__ = ['LyapunovError', 'LyapunovShapeError', 'solve_lyapunov_sym']


class LyapunovError(ArithmeticError):
    """The Lyapunov operator is singular (``F`` has eigenvalues with ``l_i + l_j = 0``)."""


class LyapunovShapeError(ValueError):
    """A matrix argument has the wrong shape, is not finite or not symmetric."""


def check_matrix(M, rows: int, cols: int, name: str, symmetric: bool = False,
                 error: type = LyapunovShapeError) -> np.ndarray:
    """``M`` as a float ``(rows, cols)`` array, finite (and symmetric); else raise ``error``.

    A 1-d ``M`` is read as a column when ``cols == 1``.  Symmetry is tested to
    ``1e-12`` relative to ``max(1, max|M|)``.  Shared by the Riccati module, which passes its
    own ``error`` type.
    """
    M = np.asarray(M, dtype=float)
    if M.ndim == 1 and cols == 1:
        M = M.reshape(-1, 1)
    if M.shape != (rows, cols):
        raise error(f'{name} must have shape ({rows}, {cols}), got {M.shape}')
    if not np.all(np.isfinite(M)):
        raise error(f'{name} must be finite')
    if symmetric and not np.allclose(M, M.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(M).max())):
        raise error(f'{name} must be symmetric')
    return M


class _SymLyapMaps:
    """Index maps for the symmetric Kronecker form of ``F^T X + X F = -C`` (built once per n).

    With ``x`` the upper-triangular entries of the symmetric ``X`` (``n(n+1)/2`` unknowns) the
    equations of the upper triangle read ``M(F) x = -c``, where ``vec(M(F)) = T vec(F)`` for a
    constant matrix ``T`` of small integers (the operator is linear in ``F``).  Every entry of
    ``M`` is a sum of at most two entries of ``F`` (a coefficient 2 is the same entry twice), so
    ``M`` is assembled by two gathers from ``[vec(F), 0]`` (:attr:`gather_a`, :attr:`gather_b`;
    index ``n*n`` is the appended zero) -- the same floating-point sums as ``T vec(F)``, without
    the dense ``(ns^2 x n^2)`` product (a third of the assembly time for n = 6).
    """

    def __init__(self, n: int):
        iu, ju = np.triu_indices(n)
        ns = iu.size
        sym = np.empty((n, n), dtype=np.intp)
        sym[iu, ju] = np.arange(ns)
        sym[ju, iu] = np.arange(ns)
        T = np.zeros((ns * ns, n * n))
        for m, (i, j) in enumerate(zip(iu, ju)):
            # (F^T X)_ij = sum_k F_ki X_kj,  (X F)_ij = sum_l X_il F_lj
            for k in range(n):
                T[m * ns + sym[k, j], k * n + i] += 1.0
                T[m * ns + sym[i, k], k * n + j] += 1.0
        zero = n * n
        gather_a = np.full(ns * ns, zero, dtype=np.intp)
        gather_b = np.full(ns * ns, zero, dtype=np.intp)
        for row in range(ns * ns):
            cols = np.flatnonzero(T[row])
            weights = T[row, cols]
            if len(cols) == 1 and weights[0] == 2.0:
                gather_a[row] = gather_b[row] = cols[0]
            elif len(cols) <= 2 and np.all(weights == 1.0):
                gather_a[row], gather_b[row] = list(cols) + [zero] * (2 - len(cols))
            else:   # cannot happen: each of the two sums contributes at most once per entry
                raise AssertionError(f'unexpected Kronecker row {row}: {cols}, {weights}')
        self.n = n
        self.ns = ns
        # Gathered in the order of M's transpose, so that the C-ordered result is M in the
        # column-major layout LAPACK uses (no copy inside dgesv).
        self.gather_a = gather_a.reshape(ns, ns).T.ravel()
        self.gather_b = gather_b.reshape(ns, ns).T.ravel()
        self.zero = np.zeros(1)
        self.flat_upper = (iu * n + ju)      # indices of the upper triangle in C.ravel()
        self.full_from_sym = sym.ravel()     # X.ravel() = x[full_from_sym]


_SYM_MAPS: dict = {}


def sym_lyap_maps(n: int) -> _SymLyapMaps:
    """The (cached) index maps for size ``n``."""
    maps = _SYM_MAPS.get(n)
    if maps is None:
        maps = _SYM_MAPS[n] = _SymLyapMaps(n)
    return maps


_dgesv = _lapack.dgesv


def lyap_sym_raw(F: np.ndarray, C: np.ndarray, maps: _SymLyapMaps) -> Optional[np.ndarray]:
    """Solve ``F^T X + X F + C = 0`` for symmetric X; None when the operator is singular.

    No input checks (the per-tick Newton step calls it with arrays it built itself).
    """
    ns = maps.ns
    f = np.concatenate((F.ravel(), maps.zero))
    M = (f[maps.gather_a] + f[maps.gather_b]).reshape(ns, ns).T     # Fortran-ordered
    rhs = -C.ravel()[maps.flat_upper]
    _, _, x, info = _dgesv(M, rhs, overwrite_a=1, overwrite_b=1)
    if info != 0:
        return None
    return x[maps.full_from_sym].reshape(maps.n, maps.n)


def solve_lyapunov_sym(F, C) -> np.ndarray:
    """Solve the continuous Lyapunov equation :math:`F^T X + X F + C = 0` for symmetric X.

    Uses the Kronecker form restricted to the ``n(n+1)/2`` independent entries of X (21 for
    n = 6): one dense LU solve, about 5x faster than
    ``scipy.linalg.solve_continuous_lyapunov`` for 6 x 6 (see ``bench/bench_riccati.py``).
    Meant for small n (the system has ``(n(n+1)/2)^2`` entries).

    Parameters
    ----------
    F : (n, n) array_like
    C : (n, n) array_like, symmetric

    Returns
    -------
    X : (n, n) ndarray, symmetric

    Raises
    ------
    LyapunovShapeError
        Bad shapes / non-finite input.
    LyapunovError
        The Lyapunov operator is singular (``F`` has eigenvalues with ``l_i + l_j = 0``).
    """
    F = np.asarray(F, dtype=float)
    if F.ndim != 2 or F.shape[0] != F.shape[1]:
        raise LyapunovShapeError(f'F must be square, got shape {F.shape}')
    n = F.shape[0]
    F = check_matrix(F, n, n, 'F')
    C = check_matrix(C, n, n, 'C', symmetric=True)
    X = lyap_sym_raw(F, C, sym_lyap_maps(n))
    if X is None:
        raise LyapunovError('Lyapunov operator is singular (eigenvalues of F with l_i + l_j = 0)')
    return X

