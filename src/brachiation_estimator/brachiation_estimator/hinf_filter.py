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

from .filter_config import (N_INPUTS, N_STATES, PHI_METHODS, FilterConfig, FilterConfigError,
                            check_definite, full_matrix)

__all__ = [
    'FilterHealth',
    'FilterInputError',
    'UpdateInfo',
    'HInfinityKalmanFilter',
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


_NOT_UPDATED = UpdateInfo(FilterHealth.NO_MEASUREMENT, math.nan, None, None)
_NOT_COMPUTED = UpdateInfo(FilterHealth.DIVERGED, math.nan, None, None)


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


def _chol(a: np.ndarray) -> Optional[np.ndarray]:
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
    L = _chol(P)                                        # P^- = L L^T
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
        if margin == 0.0 or _chol(N0 - (theta / (1.0 - margin)) * LtWL) is not None:
            G = _chol(N0 - theta * LtWL)                # N = L^T M L = G G^T
        if G is None:
            health = FilterHealth.THETA_FALLBACK
        else:
            theta_used = theta
    if G is None:
        G = _chol(N0)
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


def _measurement_missing(y) -> bool:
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
    if _measurement_missing(y):
        return x, P, UpdateInfo(FilterHealth.NO_MEASUREMENT, math.nan, None, None)
    if not (np.isfinite(x).all() and np.isfinite(P).all()):
        return x, P, UpdateInfo(FilterHealth.DIVERGED, math.nan, None, None)
    return _measurement_update(x, P, y, C, np.linalg.inv(R), W, theta, existence_margin)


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
    factor = _chol(CL @ CL.T + R)
    if factor is None:
        return math.inf
    whitened = _dtrtri(factor, lower=1)[0] @ innovation
    return math.sqrt(whitened @ whitened)


# ------------------------------------------------------------------------------- the filter class
class HInfinityKalmanFilter:
    r"""H-infinity Kalman filter of the brachiation robot (filterpy-style class).

    Call :meth:`update` with each angle measurement and :meth:`predict` with the torque applied
    until the next one (or :meth:`step` for both). The class is a thin stateful wrapper around
    :func:`hinf_update` / :func:`hinf_predict` (it uses the same core, with ``R^{-1}`` and ``C``
    built once) plus the safety logic: missing measurements, existence fallback, and reset on
    divergence.

    Parameters
    ----------
    config : FilterConfig, optional
        Validated tuning and nominal model; default :class:`FilterConfig()`.

    Attributes
    ----------
    x : ndarray (6,)
        Current estimate [rad, rad/s]: posterior after :meth:`update`, prior after
        :meth:`predict`.
    P : ndarray (6, 6)
        Its covariance.
    Q, R, W, theta
        Tuning, validated on assignment (:class:`FilterConfigError`); ``Q`` is continuous-time,
        see :class:`FilterConfig`.
    C : ndarray (m, 6)
        Measurement matrix (read-only).
    params : RobotParams
        The filter's own nominal model.
    K : ndarray (6, m) or None
        Gain of the last computed update.
    health : FilterHealth
        Outcome of the last :meth:`predict` / :meth:`update` call.
    step_count : int
        Number of :meth:`update` calls (measurement instants), including skipped ones.
    n_missing, n_theta_fallbacks, n_resets : int
        Event counters since construction.
    """

    def __init__(self, config: Optional[FilterConfig] = None) -> None:
        cfg = FilterConfig() if config is None else config
        if not isinstance(cfg, FilterConfig):
            raise FilterInputError(f'config must be a FilterConfig, got {type(cfg).__name__}')
        self.config = cfg
        self.params = cfg.params
        self._C = measurement_matrix(cfg.measured_indices)
        self._C.setflags(write=False)
        self._m = self._C.shape[0]
        self._measured = _index(cfg.measured_indices)
        self._phi_method = cfg.phi_method
        self._substeps = cfg.substeps
        self._margin = cfg.existence_margin
        self._ready = False                 # the setters below refresh the caches once at the end
        self.Q = cfg.Q
        self.R = cfg.R
        self.W = cfg.W
        self.theta = cfg.theta
        self._ready = True
        self._refresh()
        self.step_count = 0
        self.n_missing = 0
        self.n_theta_fallbacks = 0
        self.n_resets = 0
        self.K: Optional[np.ndarray] = None
        self.last_info: Optional[UpdateInfo] = None
        self.health = FilterHealth.OK
        self.reset()

    # --------------------------------------------------------------------------- tuning
    @staticmethod
    def _square(name, value, n, strict):
        """Validate a tuning matrix like :class:`FilterConfig` does (raises FilterConfigError)."""
        arr = full_matrix(name, value, n)
        check_definite(name, arr, strict)
        arr.setflags(write=False)
        return arr

    def _refresh(self) -> None:
        r"""Rebuild the matrices the step uses from ``Q, R, W, theta`` (after any of them changes).

        ``H0 = C^T R^-1 C`` and ``H(t) = H0 - t W``, so that ``N(t) = I + L^T H(t) L``
        (module docstring) costs two products; ``_H`` stacks the ``H`` of the existence check
        (at ``theta / (1 - margin)``) and of the step. ``F`` is a factor ``F^T F = Q`` with one
        row per non-zero eigenvalue, so that ``Q_d = (sqrt(dt) F M^T)^T (sqrt(dt) F M^T)``.
        """
        if not self._ready:
            return
        C, R_inv, W, theta = self._C, self._R_inv, self._W, self._theta
        self._CtRinv = C.T @ R_inv
        self._R_inv_norm = 1.0 / float(np.linalg.eigvalsh(self._R)[0])    # 1 / lambda_min(R)
        self._H0 = (self._CtRinv @ C)[np.newaxis]
        if theta == 0.0:
            self._H, self._check = self._H0, False
        elif self._margin == 0.0:
            self._H, self._check = self._H0 - theta * W, False
        else:
            self._H = np.stack((self._H0[0] - (theta / (1.0 - self._margin)) * W,
                                self._H0[0] - theta * W))
            self._check = True
        Q = self._Q
        if np.count_nonzero(Q - np.diag(Q.diagonal())) == 0:
            q = Q.diagonal()
            F = np.diag(np.sqrt(q))[q > 0.0]
        else:
            lam, V = np.linalg.eigh(Q)
            keep = lam > 0.0
            F = np.sqrt(lam[keep])[:, np.newaxis] * V[:, keep].T
        self._Q_factor = F
        self._gram = np.empty((N_STATES + F.shape[0], N_STATES))   # [Z Phi^T; sqrt(dt) F M^T]
        self._gram_top, self._gram_bottom = self._gram[:N_STATES], self._gram[N_STATES:]
        self._factor_dt = math.nan                                  # dt of _Q_factor_dt
        self._Q_factor_dt = F

    @property
    def C(self) -> np.ndarray:
        """Measurement matrix ``C`` (m, 6), read-only."""
        return self._C

    @property
    def Q(self) -> np.ndarray:
        """Continuous-time process-noise intensity (6, 6)."""
        return self._Q

    @Q.setter
    def Q(self, value) -> None:
        self._Q = self._square('Q', value, N_STATES, strict=False)
        self._refresh()

    @property
    def R(self) -> np.ndarray:
        """Measurement-noise covariance (m, m) [rad^2]; setting it recomputes ``R^{-1}``."""
        return self._R

    @R.setter
    def R(self, value) -> None:
        self._R = self._square('R', value, self._m, strict=True)
        self._R_inv = np.linalg.inv(self._R)
        self._refresh()

    @property
    def W(self) -> np.ndarray:
        """H-infinity weight (6, 6), PSD."""
        return self._W

    @W.setter
    def W(self, value) -> None:
        self._W = self._square('W', value, N_STATES, strict=False)
        self._refresh()

    @property
    def theta(self) -> float:
        """H-infinity level, >= 0."""
        return self._theta

    @theta.setter
    def theta(self, value) -> None:
        try:
            value = float(value)
        except (TypeError, ValueError) as error:
            raise FilterConfigError('theta', f'must be a real number, got {value!r}') from error
        if not (math.isfinite(value) and value >= 0.0):
            raise FilterConfigError('theta', f'must be finite and >= 0, got {value!r}')
        self._theta = value
        self._refresh()

    @property
    def P(self) -> np.ndarray:
        """Covariance of ``x`` (6, 6); assigning it drops the cached factor of the old one."""
        return self._P

    @P.setter
    def P(self, value) -> None:
        self._P = value
        self._P_factor = None

    # --------------------------------------------------------------------------- recursion
    def reset(self, x0: Optional[np.ndarray] = None, P0: Optional[np.ndarray] = None) -> None:
        """Restart from ``x0, P0`` (default: the configuration's).

        A node typically calls ``reset(x0)`` with the first measured angles and zero rates.

        Raises
        ------
        FilterInputError
            If ``x0`` or ``P0`` has the wrong shape or non-finite entries.
        """
        x = self.config.x0 if x0 is None else np.asarray(x0, dtype=float)
        P = self.config.P0 if P0 is None else np.asarray(P0, dtype=float)
        if x.shape != (N_STATES,) or not np.isfinite(x).all():
            raise FilterInputError(f'x0 must be a finite ({N_STATES},) vector, got {x!r}')
        if P.shape != (N_STATES, N_STATES) or not np.isfinite(P).all():
            raise FilterInputError(f'P0 must be a finite ({N_STATES}, {N_STATES}) matrix')
        self.x = np.array(x, dtype=float)
        self.P = np.array(P, dtype=float)

    def _snapshot(self) -> tuple:
        """The recursion's state (``x``, ``P`` and its factor), for :meth:`_restore`.

        Cheap: a step replaces these arrays and never modifies them in place.
        """
        return self.x, self._P, self._P_factor, self.K

    def _restore(self, snapshot: tuple) -> None:
        """Undo the steps since :meth:`_snapshot` (the event counters are kept)."""
        self.x, self._P, self._P_factor, self.K = snapshot

    def _diverged(self) -> FilterHealth:
        self.n_resets += 1
        self.reset()
        self.health = FilterHealth.DIVERGED
        return self.health

    def predict(self, u: np.ndarray, dt: float) -> FilterHealth:
        """Time update over ``dt`` seconds with torque ``u`` [N m] held (see :func:`hinf_predict`).

        Returns
        -------
        FilterHealth
            ``OK``, or ``DIVERGED`` (the filter was reset) if the prediction is non-finite.

        Raises
        ------
        FilterInputError
            If ``u`` is not a finite (2,) vector or ``dt`` is not finite and > 0.
        """
        u = np.asarray(u, dtype=float)
        if u.shape != (N_INPUTS,) or not np.isfinite(u).all():
            raise FilterInputError(f'u must be a finite ({N_INPUTS},) vector [N m], got {u!r}')
        if not (dt > 0.0 and math.isfinite(dt)):
            raise FilterInputError(f'dt must be finite and > 0 [s], got {dt!r}')
        return self._predict(u, dt)

    def _predict(self, u: np.ndarray, dt: float) -> FilterHealth:
        r""":meth:`predict` on a validated ``u`` and ``dt`` (the hot path).

        Same recursion as :func:`hinf_predict`, with the covariance in Gram form: with a factor
        :math:`P = Z^T Z` (kept from the update, else :math:`Z = L^T` by Cholesky),

        .. math:: P^- = \Phi P \Phi^T + Q_d = S^T S, \qquad
                  S = \begin{bmatrix} Z \Phi^T \\ \sqrt{dt}\, F M^T \end{bmatrix},

        one product that is symmetric and positive semidefinite by construction.
        """
        x = self.x
        try:
            x_pred = rk4_step(x, u, dt, self.params, self._substeps)
            A, _ = linearize(x, u, self.params)                      # at the posterior (x, u)
            Ad = A * dt
            M = _EYE + 0.5 * Ad                                      # shared by Phi and Q_d
            if self._phi_method == 'taylor2':
                Phi = _EYE + Ad @ M                                  # I + A dt + (A dt)^2 / 2
            else:
                Phi = scipy.linalg.expm(Ad)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            # e.g. the model overflowing on a runaway estimate
            return self._diverged()
        Z = self._P_factor
        if Z is None:
            L = _chol(self._P)
            Z = None if L is None else L.T
        if Z is None:                                                # P not definite: plain form
            P_pred = Phi @ self._P @ Phi.T + dt * (M @ self._Q @ M.T)
            P_pred = 0.5 * (P_pred + P_pred.T)
        else:
            if dt != self._factor_dt:
                self._Q_factor_dt = math.sqrt(dt) * self._Q_factor
                self._factor_dt = dt
            S = self._gram
            np.matmul(Z, Phi.T, out=self._gram_top)
            np.matmul(self._Q_factor_dt, M.T, out=self._gram_bottom)
            P_pred = S.T @ S
        if not _finite(x_pred, P_pred):
            return self._diverged()
        self.x, self.P = x_pred, P_pred
        self.health = FilterHealth.OK
        return self.health

    def update(self, y: Optional[np.ndarray], gate: float = math.inf) -> FilterHealth:
        """Measurement update with angles ``y`` [rad] (see :func:`hinf_update`).

        ``y = None`` or a ``y`` containing NaN skips the update (``NO_MEASUREMENT``); keep calling
        :meth:`predict`.

        Parameters
        ----------
        y : ndarray (m,) or None
            Measured angles [rad].
        gate : float, optional
            Innovation gate: if the Mahalanobis distance of the innovation,
            :math:`d = \\sqrt{\\nu^T (C P^- C^T + R)^{-1} \\nu}` [-], exceeds ``gate``, the
            update is not applied (``NO_MEASUREMENT``, the filter unchanged,
            ``last_info.gated``). Default: no gate. ``d`` is computed (``last_info.distance``)
            only when the bound :math:`|\\nu|^2 / \\lambda_{min}(R) \\ge d^2` exceeds
            ``gate^2``; otherwise the measurement passes and ``distance`` is NaN.

        Returns
        -------
        FilterHealth

        Raises
        ------
        FilterInputError
            If ``y`` is not ``None`` and does not have shape (m,).
        """
        self.step_count += 1
        if y is not None:
            y = np.asarray(y, dtype=float)
            if y.shape != (self._m,):
                raise FilterInputError(f'y must have shape ({self._m},), got {y.shape}')
        if _measurement_missing(y):
            self.n_missing += 1
            self.last_info = _NOT_UPDATED
            self.health = FilterHealth.NO_MEASUREMENT
            return self.health
        return self._update(y, gate)

    def _update(self, y: np.ndarray, gate: float) -> FilterHealth:
        """:meth:`update` on a finite (m,) ``y``, without counting the step (the hot path).

        The recursion of :func:`_measurement_update` with ``N(t) = I + L^T H(t) L`` from the
        cached ``H`` (see :meth:`_refresh`), both ``N`` in one stacked product.
        """
        x = self.x
        L = _chol(self._P)                                           # P^- = L L^T
        if L is None:
            self.last_info = _NOT_COMPUTED
            return self._diverged()
        innovation = y - x[self._measured]                           # rad
        distance = math.nan
        # S = C P^- C^T + R >= R, so d^2 <= |nu|^2 / lambda_min(R): the exact distance is only
        # needed when that cheap bound exceeds the gate (|nu| > gate sqrt(lambda_min(R)): 1 rad
        # with the defaults)
        if gate < math.inf and (innovation @ innovation) * self._R_inv_norm > gate * gate:
            distance = _mahalanobis(L[self._measured], self._R, innovation)
            if not distance <= gate:
                self.last_info = UpdateInfo(FilterHealth.NO_MEASUREMENT, math.nan, None,
                                            innovation, distance, True)
                self.health = FilterHealth.NO_MEASUREMENT
                return self.health
        N = L.T @ (self._H @ L)
        N += _EYE
        health = FilterHealth.OK
        theta_used = self._theta
        U = None
        if not self._check or _definite_in_place(N[0]):
            U = _upper_factor_in_place(N[-1])                        # N = L^T M L = U^T U
        if U is None:
            health = FilterHealth.THETA_FALLBACK
            theta_used = 0.0
            U = _upper_factor_in_place(L.T @ (self._H0[0] @ L) + _EYE)
            if U is None:                                            # only with NaN/inf in P
                self.last_info = _NOT_COMPUTED
                return self._diverged()
        U_inv, _ = _dtrtri(U, lower=0)                               # upper-triangular U^-1
        Z = U_inv.T @ L.T                                            # Z = G^-1 L^T, G = U^T
        P_post = Z.T @ Z                                             # = L N^-1 L^T = P^- D
        K = P_post @ self._CtRinv                                    # = P^- D C^T R^-1
        x_post = x + K @ innovation
        info = UpdateInfo(health, theta_used, K, innovation, distance, False)
        self.last_info = info
        if not _finite(x_post, P_post):
            return self._diverged()
        if health == FilterHealth.THETA_FALLBACK:
            self.n_theta_fallbacks += 1
        self.x, self.K = x_post, K
        self._P, self._P_factor = P_post, Z
        self.health = health
        return health

    def step(self, y: Optional[np.ndarray], u: np.ndarray, dt: float) -> np.ndarray:
        """One sample: :meth:`update` with ``y``, then :meth:`predict` with ``u`` over ``dt``.

        Returns
        -------
        ndarray (6,)
            The *posterior* estimate at the measurement instant (a copy), i.e. the value to feed
            the controller that computes ``u``. ``health`` holds the worse of the two outcomes.
        """
        h_update = self.update(y)
        x_post = self.x.copy()
        h_predict = self.predict(u, dt)
        self.health = max(h_update, h_predict)
        return x_post
