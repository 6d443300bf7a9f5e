"""The model's hot path compiled with numba: the same source, not a second copy of the physics.

:func:`accel` (joint accelerations), :func:`rk4` (RK4 steps) and :func:`jacobians` (exact
``A, B``) are :func:`numba.njit` compilations of the plain-float functions
:func:`~.dynamics._accel`, :func:`~.integration._rk4` and :func:`~.dynamics._jacobians` that the
numpy backend runs, so the two backends compute the same floating-point operations (in practice
bit for bit: ``test_kernels``). A compiled function resolves the functions it calls when it is
compiled, so :func:`_compile` hands it the compiled versions of its callees.

:func:`rk4_step` and :func:`linearize` take arrays and the model (its constants as a read-only
array, :func:`dyn_array`); the compiled filter and Riccati kernels call :func:`rk4_into` and
:func:`jacobians` from compiled code. Imported only when the ``numba`` backend runs
(:mod:`.kernels`); importing it compiles or loads the kernels from the on-disk cache.

``error_model='numpy'``: a division by zero gives inf/nan as in numpy instead of raising, and the
callers' finiteness checks catch it (the plain-float reference raises ``ZeroDivisionError`` there,
which the same callers treat as the same failure).
"""
from __future__ import annotations

import hashlib
import math
import importlib.util
import types
from pathlib import Path

import numpy as np
from numba import njit

from . import dynamics, integration
from .kernels import dyn_array
from .params import RobotParams

COMPILED_SOURCES = ('brachiation_model.dynamics', 'brachiation_model.integration',
                    'brachiation_model.compiled', 'brachiation_estimator.filter_kernel',
                    'brachiation_control.riccati_kernel')
"""Every module with compiled functions. numba invalidates a cached function only when its own
file changes, not when a compiled function it calls (from another file) does -- the RK4 of
integration.py calls dynamics.py's accelerations -- so :func:`_drop_stale_cache` keys the cache on
all of them."""


def _drop_stale_cache() -> None:
    """Delete the numba cache files of :data:`COMPILED_SOURCES` when any of them changed.

    The digest of their sources is kept in ``__pycache__/kernels.digest`` beside this file; the
    cache is in the ``__pycache__`` folder beside each source (numba's default; a
    ``NUMBA_CACHE_DIR`` elsewhere is not cleaned).
    """
    files = []
    for name in COMPILED_SOURCES:
        try:
            files.append(Path(importlib.util.find_spec(name).origin))
        except ImportError:           # a package not installed: nothing of it to compile
            pass
    digest = hashlib.sha256(b''.join(f.read_bytes() for f in files)).hexdigest()
    stamp = Path(__file__).parent / '__pycache__' / 'kernels.digest'
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    for source in files:
        for cached in (source.parent / '__pycache__').glob(f'{source.stem}.*.nb[ic]'):
            cached.unlink(missing_ok=True)
    try:
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:       # a read-only install: numba then caches elsewhere or not at all
        pass


_drop_stale_cache()

__all__ = ['JIT', 'accel', 'dyn_array', 'jacobians', 'linearize', 'matmul', 'rk4', 'rk4_into',
           'rk4_step', 'tmatmul']

JIT = dict(cache=True, error_model='numpy', nogil=True)
"""Options of every kernel of the package (and of the filter's and the Riccati solver's)."""


def _compile(fn, **callees):
    """``njit(fn)`` with the global names ``callees`` bound to compiled functions."""
    if callees:
        fn = types.FunctionType(fn.__code__, {**fn.__globals__, **callees}, fn.__name__,
                                fn.__defaults__, fn.__closure__)
    return njit(**JIT)(fn)


accel = _compile(dynamics._accel)
rk4 = _compile(integration._rk4, _accel=accel)
_jacobians_tuple = _compile(dynamics._jacobians)


@njit(**JIT)
def matmul(X, Y):
    """``X @ Y`` (2-d) as plain loops: for the small matrices of the kernels faster than BLAS."""
    n, k = X.shape
    m = Y.shape[1]
    Z = np.zeros((n, m))
    for i in range(n):
        for l in range(k):
            x = X[i, l]
            for j in range(m):
                Z[i, j] += x * Y[l, j]
    return Z


@njit(**JIT)
def tmatmul(X, Y):
    """``X.T @ Y`` as plain loops."""
    k, n = X.shape
    m = Y.shape[1]
    Z = np.zeros((n, m))
    for l in range(k):
        for i in range(n):
            x = X[l, i]
            for j in range(m):
                Z[i, j] += x * Y[l, j]
    return Z


@njit(**JIT)
def chol_lower(M):
    """``(G, ok)``: lower ``G`` with ``G G^T = M`` (reads the lower triangle), ``ok`` False when
    ``M`` is not positive definite (or has NaN on the way). Plain loops, for the kernels'
    small matrices; the one Cholesky of the Riccati and filter kernels."""
    n = M.shape[0]
    G = np.zeros((n, n))
    for j in range(n):
        d = M[j, j]
        for c in range(j):
            d -= G[j, c] * G[j, c]
        if not d > 0.0:
            return G, False
        g = math.sqrt(d)
        G[j, j] = g
        for i in range(j + 1, n):
            s = M[i, j]
            for c in range(j):
                s -= G[i, c] * G[j, c]
            G[i, j] = s / g
    return G, True


@njit(**JIT)
def _constants(k):
    """The 13 model constants of the array ``k`` as a tuple (what the plain-float code unpacks)."""
    return (k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], k[8], k[9], k[10], k[11], k[12])


@njit(**JIT)
def jacobians(k, x, u):
    """``(A (6, 6), B (6, 2))`` at ``(x, u)`` for the constants array ``k``."""
    return _jacobians_tuple(_constants(k), x[0], x[1], x[2], x[3], x[4], x[5], u[0], u[1])


@njit(**JIT)
def rk4_into(k, x, u, h, n, out):
    """``n`` RK4 steps of size ``h`` from ``x`` with ``u`` held, written into ``out`` (6,)."""
    s = rk4(_constants(k), (x[0], x[1], x[2], x[3], x[4], x[5]), u[0], u[1], h, n)
    out[0], out[1], out[2], out[3], out[4], out[5] = s
    return out


def _array(v) -> np.ndarray:
    if type(v) is np.ndarray and v.dtype == np.float64:
        return v
    return np.asarray(v, dtype=float)


def rk4_step(params: RobotParams, x, u, dt: float, substeps: int) -> np.ndarray:
    """:func:`~.integration.rk4_step` on the compiled kernel."""
    return rk4_into(dyn_array(params), _array(x), _array(u), dt / substeps, substeps,
                    np.empty(6))


def linearize(params: RobotParams, x, u):
    """:func:`~.dynamics.linearize` on the compiled kernel."""
    return jacobians(dyn_array(params), _array(x), _array(u))
