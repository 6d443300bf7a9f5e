"""Small LAPACK-level helpers of the filter's fast path (:mod:`.hinf_filter`): in-place Cholesky
checks and factors, a cheap finiteness test, index views and the innovation's Mahalanobis
distance. Moved out of :mod:`.hinf_filter` unchanged (that module stays under 500 lines).

The module imports only numpy, scipy and :mod:`.hinf_recursion`.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np
# Raw LAPACK: ~1 us per 6x6 call and single-threaded in OpenBLAS (dtrtrs/dpotri are threaded
# there and, with idle worker threads spinning, made the step 2-6x slower on a loaded 2-core box).
from scipy.linalg.lapack import dpotrf as _dpotrf, dtrtri as _dtrtri

from .hinf_recursion import chol_lower

__all__ = []


def _definite_in_place(a: np.ndarray) -> bool:
    """Whether the symmetric C-ordered ``a`` is positive definite; ``a`` is destroyed.

    ``a.T`` is Fortran-ordered, so LAPACK factors it in place without the copy it would make of
    ``a`` (0.4 us instead of 1.4 us for 6x6); its upper triangle is ``a``'s lower one.
    """
    return _dpotrf(a.T, 0, 0, 1)[1] == 0


def _upper_factor_in_place(a: np.ndarray) -> Optional[np.ndarray]:
    """Upper Cholesky factor ``U`` (``U^T U = a``, Fortran-ordered, other triangle zeroed) of the
    symmetric C-ordered ``a``, computed in ``a``'s storage (``a`` is destroyed); ``None`` if ``a``
    is not positive definite. Reads ``a``'s lower triangle.
    """
    factor, info = _dpotrf(a.T, 0, 1, 1)
    return factor if info == 0 else None


def _finite(x: np.ndarray, P: np.ndarray) -> bool:
    """Whether every entry of ``x`` and ``P`` is finite, in ~0.6 us (a third of ``np.isfinite``).

    One Python sum over both: a NaN or inf anywhere makes it non-finite. So does an overflow
    of the sum (entries ~1e308), which is a runaway estimate anyway.
    """
    return math.isfinite(sum(x.tolist()) + sum(P.ravel().tolist()))


def _index(indices):
    """``indices`` as a slice when they are evenly spaced (a view, ~10x cheaper than a list)."""
    idx = list(indices)
    step = idx[1] - idx[0] if len(idx) > 1 else 1
    if step > 0 and idx == list(range(idx[0], idx[-1] + 1, step)):
        return slice(idx[0], idx[-1] + 1, step)
    return idx


def _mahalanobis(CL: np.ndarray, R: np.ndarray, innovation: np.ndarray) -> float:
    r"""Distance :math:`\sqrt{\nu^T S^{-1} \nu}`, :math:`S = (CL)(CL)^T + R = C P C^T + R`.

    ``inf`` if ``S`` is not positive definite (only with a broken ``P``).
    """
    factor = chol_lower(CL @ CL.T + R)
    if factor is None:
        return math.inf
    whitened = _dtrtri(factor, lower=1)[0] @ innovation
    return math.sqrt(whitened @ whitened)
