r"""H-infinity Kalman filter for the 3-link brachiation robot (paper Sec. 4.2, eqs. 74-75).

The recursion is the H-infinity filter of Simon, *Optimal State Estimation* (2006), ch. 11, split
into a measurement update and a time update as in the paper:

Measurement update (eq. 74)

.. math::

    D &= [I - \theta W P^- + C^T R^{-1} C P^-]^{-1}, \\
    K &= P^- D C^T R^{-1}, \\
    \hat x &= \hat x^- + K (y - C \hat x^-), \qquad P^+ = P^- D .

Time update (eq. 75, with two deliberate deviations, see below)

.. math::

    \hat x^-(k+1) = \mathrm{RK4}(\hat x, u, T_s), \qquad
    P^-(k+1) = \Phi P^+ \Phi^T + Q_d, \quad \Phi \approx e^{A T_s} .

The recursion requires the existence condition
:math:`P^{-\,-1} - \theta W + C^T R^{-1} C \succ 0` at every step; it is checked by a Cholesky
attempt and, if it fails, the step is computed with :math:`\theta = 0` (a Kalman step) and
reported as :attr:`FilterHealth.THETA_FALLBACK`.

Implementation notes
--------------------
*Posterior covariance.* With :math:`P^- = L L^T` (Cholesky) and
:math:`M = P^{-\,-1} - \theta W + C^T R^{-1} C`,

.. math::

    P^- D = M^{-1} = L N^{-1} L^T, \qquad
    N = L^T M L = I - \theta L^T W L + (C L)^T R^{-1} (C L),

so one Cholesky factorization :math:`N = G G^T` both *checks* the existence condition (a
congruence preserves definiteness, and :math:`N` is well scaled, unlike :math:`P^{-\,-1}`) and
*computes* :math:`P^+ = Z^T Z`, :math:`Z = G^{-1} L^T`, which is symmetric positive definite by
construction. This is algebraically identical to the printed :math:`P^- D`; no :math:`P^{-1}` is
ever formed. For :math:`\theta = 0` it reduces to the textbook Kalman update
:math:`P^+ = (I - K C) P^-`, :math:`K = P^- C^T (C P^- C^T + R)^{-1}` (tested to 1e-12).

*State propagation.* The paper propagates :math:`A(k) \hat x(k) + B(k) u(k)` with the Jacobians of
the current linearization. The linearization about :math:`(x^*, u^*)` is the *affine* model
:math:`\dot x \approx f(x^*, u^*) + A (x - x^*) + B (u - u^*)`; dropping the offset
:math:`f(x^*, u^*) - A x^* - B u^*` is simply wrong away from the origin (e.g. gravity vanishes).
We therefore propagate the estimate with the nonlinear model over the sample period (RK4 with the
input held), which is the standard extended-filter practice and exact up to the integrator error.

*Covariance discretization.* :math:`\Phi = I + A T_s + (A T_s)^2/2` (``'taylor2'``, default) or
:func:`scipy.linalg.expm` (``'expm'``); :math:`Q_d = T_s (I + A T_s/2) Q (I + A T_s/2)^T`, which
equals the Van Loan integral :math:`\int_0^{T_s} e^{A s} Q e^{A^T s} ds` to second order and is
positive semidefinite by construction. Errors and costs are measured in ``docs/estimator.md``.

The class :class:`~.hinf_filter.HInfinityKalmanFilter` runs the same recursion on a fast path
(cached products, raw LAPACK, the covariance in Gram form); ``test_estimator_math`` checks the
two against each other and against a textbook Kalman filter.

The module has no I/O and imports only numpy, scipy and :mod:`brachiation_model`.
"""

from __future__ import annotations

import enum
import math
from typing import NamedTuple, Optional, Tuple

import numpy as np
import scipy.linalg
# Raw LAPACK: ~1 us per 6x6 call and single-threaded in OpenBLAS (dtrtrs/dpotri are threaded
# there and, with idle worker threads spinning, made the step 2-6x slower on a loaded 2-core box).
from scipy.linalg.lapack import dpotrf as _dpotrf, dtrtri as _dtrtri

from brachiation_model import RobotParams, linearize, rk4_step

from .filter_config import N_STATES, PHI_METHODS

__all__ = [
    'FilterHealth',
    'FilterInputError',
    'UpdateInfo',
    'hinf_predict',
    'hinf_update',
    'discretize_jacobian',
    'discretize_process_noise',
    'measurement_matrix',
    'van_loan_discretization',
]

_EYE = np.eye(N_STATES)
_EYE.setflags(write=False)


def _eye(n: int) -> np.ndarray:
    """Identity of size ``n``; the 6x6 one is built once (read-only)."""
    return _EYE if n == N_STATES else np.eye(n)


class FilterHealth(enum.IntEnum):
    """Outcome of the last filter call (the integer codes are part of the message contract).

    Attributes
    ----------
    OK : 0
        Normal step.
    NO_MEASUREMENT : 1
        ``y`` was ``None`` or contained NaN: the update was skipped, prediction continues.
    THETA_FALLBACK : 2
        The existence condition failed at the configured ``theta``; this step used
        ``theta = 0`` (a Kalman step).
    DIVERGED : 3
        The estimate or covariance became non-finite (or the covariance lost definiteness);
        the filter was reset to ``x0, P0``.
    """

    OK = 0
    NO_MEASUREMENT = 1
    THETA_FALLBACK = 2
    DIVERGED = 3


class FilterInputError(ValueError):
    """An argument of a filter call (state, covariance, input, measurement, dt) is malformed."""


class UpdateInfo(NamedTuple):
    """Diagnostics of one measurement update.

    Attributes
    ----------
    health : FilterHealth
        ``OK``, ``NO_MEASUREMENT``, ``THETA_FALLBACK`` or ``DIVERGED``.
    theta_used : float
        The ``theta`` actually applied (0 on fallback, NaN if no update was computed).
    K : ndarray (n, m) or None
        The gain ``K = P^- D C^T R^{-1}``; ``None`` if no update was computed.
    innovation : ndarray (m,) or None
        ``y - C x^-`` [rad]; ``None`` if no update was computed.
    distance : float
        Mahalanobis distance of the innovation, ``sqrt(nu^T (C P^- C^T + R)^-1 nu)`` [-], when an
        innovation gate was applied (else NaN).
    gated : bool
        Whether the gate rejected the measurement (then no update was applied).
    """

    health: FilterHealth
    theta_used: float
    K: Optional[np.ndarray]
    innovation: Optional[np.ndarray]
    distance: float = math.nan
    gated: bool = False



# ------------------------------------------------------------------------------- discretization
def discretize_jacobian(A: np.ndarray, dt: float, method: str = 'taylor2') -> np.ndarray:
    r"""Transition matrix :math:`\Phi \approx e^{A\,dt}` of the continuous Jacobian ``A``.

    Parameters
    ----------
    A : ndarray (n, n)
        Continuous-time Jacobian :math:`\partial f / \partial x` [1/s].
    dt : float
        Sample period [s].
    method : {'taylor2', 'expm'}
        ``'taylor2'``: :math:`I + A\,dt + (A\,dt)^2/2` (local error :math:`\|A dt\|^3/6`);
        ``'expm'``: :func:`scipy.linalg.expm` (Pade, ~10x slower).

    Returns
    -------
    ndarray (n, n)
    """
    Ad = A * dt
    if method == 'taylor2':
        I = _eye(A.shape[0])
        return I + Ad @ (I + 0.5 * Ad)                  # = I + A dt + (A dt)^2 / 2
    if method == 'expm':
        return scipy.linalg.expm(Ad)
    raise FilterInputError(f'method must be one of {PHI_METHODS}, got {method!r}')


def discretize_process_noise(A: np.ndarray, Q: np.ndarray, dt: float) -> np.ndarray:
    r"""Discrete process-noise covariance :math:`Q_d = dt\,(I + A\,dt/2)\,Q\,(I + A\,dt/2)^T`.

    Second-order accurate approximation of the Van Loan integral
    :math:`\int_0^{dt} e^{A s} Q e^{A^T s} ds = Q dt + (A Q + Q A^T) dt^2/2 + O(dt^3)`, and, unlike
    the truncated series, positive semidefinite for every PSD ``Q``.

    Parameters
    ----------
    A : ndarray (n, n)
        Continuous-time Jacobian [1/s].
    Q : ndarray (n, n)
        Continuous-time process-noise intensity (state units^2 / s).
    dt : float
        Sample period [s].
    """
    M = _eye(A.shape[0]) + (0.5 * dt) * A
    return dt * (M @ Q @ M.T)


def van_loan_discretization(A: np.ndarray, Q: np.ndarray, dt: float):
    r"""Exact ``(Φ, Q_d)`` of ``ẋ = A x + w``, ``E[w wᵀ] = Q δ`` over ``dt`` (Van Loan 1978).

    :math:`Φ = e^{A dt}`, :math:`Q_d = \int_0^{dt} e^{A s} Q e^{A^T s} ds`, from one ``expm`` of
    the block matrix ``[[-A, Q], [0, Aᵀ]] dt``. The reference the fast approximations
    (:func:`discretize_jacobian`, :func:`discretize_process_noise`) are checked against; too slow
    for the filter step itself.
    """
    n = A.shape[0]
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n] = -A
    big[:n, n:] = Q
    big[n:, n:] = A.T
    E = scipy.linalg.expm(big * dt)
    Phi = E[n:, n:].T
    return Phi, Phi @ E[:n, n:]


def measurement_matrix(measured_indices=(0, 2, 4), n: int = N_STATES) -> np.ndarray:
    """Selection matrix ``C = I_n[measured_indices, :]`` (angles only by default)."""
    return np.eye(n)[list(measured_indices), :]


# ------------------------------------------------------------------------------- pure functions
def hinf_predict(x: np.ndarray, P: np.ndarray, u: np.ndarray, dt: float, params: RobotParams,
                 Q: np.ndarray, *, phi_method: str = 'taylor2',
                 substeps: int = 1) -> Tuple[np.ndarray, np.ndarray]:
    r"""Time update (paper eq. 75, nonlinear state propagation).

    .. math::

        x^-(k+1) = \mathrm{RK4}_{dt}(f, x, u), \qquad
        P^-(k+1) = \Phi P \Phi^T + Q_d, \quad
        \Phi \approx e^{A dt},\; A = \partial f/\partial x\,(x, u),

    with :math:`Q_d` from :func:`discretize_process_noise`. ``P`` here is the *posterior*
    covariance :math:`P^- D` of the preceding update (or any covariance of ``x``).

    Parameters
    ----------
    x : ndarray (6,)
        State estimate [rad, rad/s] at time k (posterior).
    P : ndarray (6, 6)
        Its covariance.
    u : ndarray (2,)
        Joint torques [N m], held constant over ``dt``.
    dt : float
        Prediction horizon [s], > 0.
    params : RobotParams
        The filter's (nominal) model.
    Q : ndarray (6, 6)
        Continuous-time process-noise intensity (see :class:`FilterConfig`).
    phi_method : {'taylor2', 'expm'}
        See :func:`discretize_jacobian`.
    substeps : int
        RK4 substeps within ``dt``.

    Returns
    -------
    x_pred : ndarray (6,)
    P_pred : ndarray (6, 6)
        Symmetric. Non-finite values are returned as they are (the class detects and resets).
    """
    x_pred = rk4_step(x, u, dt, params, substeps=substeps)
    A, _ = linearize(x, u, params)                      # at the posterior (x, u)
    Ad = A * dt
    I = _eye(Ad.shape[0])
    M = I + 0.5 * Ad                                    # shared by Phi and Q_d
    if phi_method == 'taylor2':
        Phi = I + Ad @ M                                # = I + A dt + (A dt)^2 / 2
    elif phi_method == 'expm':
        Phi = scipy.linalg.expm(Ad)
    else:
        raise FilterInputError(f'phi_method must be one of {PHI_METHODS}, got {phi_method!r}')
    P_pred = Phi @ P @ Phi.T + dt * (M @ Q @ M.T)      # Q_d, see discretize_process_noise
    P_pred = 0.5 * (P_pred + P_pred.T)
    return x_pred, P_pred


def chol_lower(a: np.ndarray) -> Optional[np.ndarray]:
    """Lower Cholesky factor of a symmetric matrix, or ``None`` if it is not positive definite.

    Raw LAPACK ``dpotrf`` (~1 us for 6x6, vs ~6 us for :func:`numpy.linalg.cholesky`); reads the
    lower triangle only. NaN inputs are *not* detected here (LAPACK propagates them); callers
    check the finiteness of their results.
    """
    factor, info = _dpotrf(a, lower=1)
    return factor if info == 0 else None


def _all_finite(x: np.ndarray, P: np.ndarray) -> bool:
    """Whether ``x`` and the symmetric ``P`` are finite (no FP warnings, ~3 us).

    Any NaN/inf of ``P = Z^T Z`` or ``Phi P Phi^T + Q_d`` shows on its diagonal (a NaN in row j of
    a factor poisons entry jj), so checking the diagonal suffices.
    """
    return bool(np.isfinite(x).all() and np.isfinite(P.diagonal()).all())


def _measurement_update(x, P, y, C, R_inv, W, theta, margin):
    """Core of :func:`hinf_update` on validated arrays; ``R_inv = R^{-1}`` precomputed.

    Returns ``(x_post, P_post, UpdateInfo)``; on ``DIVERGED`` the inputs are returned unchanged.
    """
    L = chol_lower(P)                                        # P^- = L L^T
    if L is None:
        return x, P, UpdateInfo(FilterHealth.DIVERGED, math.nan, None, None)
    CL = C @ L
    N0 = _eye(P.shape[0]) + CL.T @ R_inv @ CL           # L^T (P^-1 + C^T R^-1 C) L, > 0
    health = FilterHealth.OK
    theta_used = 0.0
    G = None
    if theta > 0.0:
        LtWL = L.T @ W @ L
        # existence condition (with margin): N0 - theta/(1-margin) L^T W L > 0
        if margin == 0.0 or chol_lower(N0 - (theta / (1.0 - margin)) * LtWL) is not None:
            G = chol_lower(N0 - theta * LtWL)                # N = L^T M L = G G^T
        if G is None:
            health = FilterHealth.THETA_FALLBACK
        else:
            theta_used = theta
    if G is None:
        G = chol_lower(N0)
        if G is None:                                   # only with NaN/inf in P
            return x, P, UpdateInfo(FilterHealth.DIVERGED, math.nan, None, None)
    G_inv, _ = _dtrtri(G, lower=1)                      # lower-triangular G^-1
    Z = G_inv @ L.T                                     # Z = G^-1 L^T
    P_post = Z.T @ Z                                    # = L N^-1 L^T = P^- D
    K = P_post @ C.T @ R_inv                            # = P^- D C^T R^-1
    innovation = y - C @ x                              # rad
    x_post = x + K @ innovation
    if not _all_finite(x_post, P_post):
        return x, P, UpdateInfo(FilterHealth.DIVERGED, theta_used, K, innovation)
    return x_post, P_post, UpdateInfo(health, theta_used, K, innovation)


def measurement_missing(y) -> bool:
    return y is None or not np.isfinite(y).all()


def hinf_update(x: np.ndarray, P: np.ndarray, y: Optional[np.ndarray], R: np.ndarray,
                W: np.ndarray, theta: float, *, C: Optional[np.ndarray] = None,
                existence_margin: float = 0.0) -> Tuple[np.ndarray, np.ndarray, UpdateInfo]:
    r"""Measurement update of the H-infinity Kalman filter (paper eq. 74).

    .. math::

        D = [I - \theta W P^- + C^T R^{-1} C P^-]^{-1}, \quad
        K = P^- D C^T R^{-1}, \quad
        \hat x = \hat x^- + K (y - C \hat x^-), \quad P^+ = P^- D,

    provided :math:`P^{-\,-1} - \theta W + C^T R^{-1} C \succ 0` (checked); otherwise the step uses
    :math:`\theta = 0` and reports ``THETA_FALLBACK``. :math:`P^- D` is computed in the congruent
    form :math:`L (L^T M L)^{-1} L^T` described in the module docstring.

    Parameters
    ----------
    x : ndarray (n,)
        Prior estimate :math:`\hat x^-` [rad, rad/s].
    P : ndarray (n, n)
        Prior covariance :math:`P^-`, symmetric positive definite.
    y : ndarray (m,) or None
        Measurement [rad]; ``None`` or any NaN skips the update (``NO_MEASUREMENT``).
    R : ndarray (m, m)
        Measurement-noise covariance [rad^2], symmetric positive definite.
    W : ndarray (n, n)
        H-infinity weight, symmetric PSD.
    theta : float
        H-infinity level, >= 0 (0 gives the Kalman filter).
    C : ndarray (m, n), optional
        Measurement matrix; default rows (0, 2, 4) of :math:`I_6` (the joint angles).
    existence_margin : float, optional
        Check the condition at :math:`\theta/(1 - \mathrm{margin})` (default 0: the bare
        condition); bounds :math:`P^+ \preceq P^+_{KF}/\mathrm{margin}`.

    Returns
    -------
    x_post : ndarray (n,)
    P_post : ndarray (n, n)
    info : UpdateInfo
        Health, theta actually used, gain and innovation. On ``NO_MEASUREMENT`` and
        ``DIVERGED`` ``x`` and ``P`` are returned unchanged.

    Raises
    ------
    FilterInputError
        If shapes disagree or ``theta`` / ``existence_margin`` is out of range.
    """
    x = np.asarray(x, dtype=float)
    P = np.asarray(P, dtype=float)
    n = x.shape[0] if x.ndim == 1 else -1
    if x.ndim != 1 or P.shape != (n, n):
        raise FilterInputError(f'x must be (n,) and P (n, n); got {x.shape} and {P.shape}')
    C = measurement_matrix() if C is None else np.asarray(C, dtype=float)
    if C.ndim != 2 or C.shape[1] != n:
        raise FilterInputError(f'C must be (m, {n}), got {C.shape}')
    m = C.shape[0]
    R = np.asarray(R, dtype=float)
    W = np.asarray(W, dtype=float)
    if R.shape != (m, m) or W.shape != (n, n):
        raise FilterInputError(f'R must be ({m}, {m}) and W ({n}, {n}); got {R.shape}, {W.shape}')
    theta = float(theta)
    if not theta >= 0.0 or not math.isfinite(theta):
        raise FilterInputError(f'theta must be finite and >= 0, got {theta!r}')
    if not 0.0 <= existence_margin < 1.0:
        raise FilterInputError(f'existence_margin must be in [0, 1), got {existence_margin!r}')
    if y is not None:
        y = np.asarray(y, dtype=float)
        if y.shape != (m,):
            raise FilterInputError(f'y must have shape ({m},), got {y.shape}')
    if measurement_missing(y):
        return x, P, UpdateInfo(FilterHealth.NO_MEASUREMENT, math.nan, None, None)
    if not (np.isfinite(x).all() and np.isfinite(P).all()):
        return x, P, UpdateInfo(FilterHealth.DIVERGED, math.nan, None, None)
    return _measurement_update(x, P, y, C, np.linalg.inv(R), W, theta, existence_margin)
