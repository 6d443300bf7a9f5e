r"""The H-infinity Kalman filter as a stateful object: the recursion of :mod:`.hinf_recursion` on a
fast path, plus its safety logic (missing measurements, existence fallback, reset on divergence).

:class:`HInfinityKalmanFilter` computes exactly the equations of :func:`~.hinf_recursion.hinf_update`
and :func:`~.hinf_recursion.hinf_predict` (paper eqs. 74-75), arranged for a 1 kHz loop: ``R^-1``,
``C^T R^-1 C`` and a factor of ``Q`` cached per tuning (:meth:`HInfinityKalmanFilter._refresh`),
the posterior kept as a factor ``P = Z^T Z`` so the prediction is one Gram product, raw LAPACK
calls in place. ``test_estimator_math`` checks it against the pure functions and, independently,
against a textbook Kalman filter (``theta = 0``). With a non-zero ``disturbance_Q`` or
``parameter_Q`` the state is augmented, ``[x; d; p]`` (:mod:`.disturbance_model`). No I/O;
imports only numpy, scipy and :mod:`brachiation_model`.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np
import scipy.linalg
from scipy.linalg.lapack import dtrtri as _dtrtri   # raw LAPACK: see filter_lapack

from brachiation_model import kernels as _kernels, linearize, rk4_step
from brachiation_model.kernels import dyn_array as _dyn_array

from .disturbance_model import (augmented_prediction, augmented_start, block_diagonal,
                                coefficient_basis)
from .filter_lapack import (_definite_in_place, _finite, _index, _mahalanobis,
                            _upper_factor_in_place)
from .filter_config import FilterConfig
from .hinf_recursion import (FilterHealth, FilterInputError, UpdateInfo, chol_lower,
                             measurement_matrix, measurement_missing)

__all__ = ['HInfinityKalmanFilter']

_NOT_UPDATED = UpdateInfo(FilterHealth.NO_MEASUREMENT, math.nan, None, None)
_NOT_COMPUTED = UpdateInfo(FilterHealth.DIVERGED, math.nan, None, None)


def _tuning(name: str, doc: str) -> property:
    """A tuning attribute: reads ``_<name>``; an assignment goes through ``_retune``."""
    return property(lambda self: getattr(self, '_' + name),
                    lambda self, value: self._retune(**{name: value}), doc=doc)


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
    x : ndarray (6,); (12,) by default, (9,) or (15,) with disturbance states
        Current estimate [rad, rad/s] (then ``d`` [N m], then ``p``): posterior after
        :meth:`update`, prior after :meth:`predict`.
    P : ndarray (n, n)
        Its covariance.
    Q, R, W, theta
        Tuning; an assignment goes through :meth:`FilterConfig.replace` (validated there,
        :class:`FilterConfigError`) and updates :attr:`config`. ``Q`` is continuous-time.
    C : ndarray (m, n)
        Measurement matrix (read-only).
    n_disturbances, n_parameters : int
        Disturbance states (0, or 3 with ``config.disturbance_Q`` non-zero) and mass / inertia
        error states (0, or 6 with ``config.parameter_Q > 0``).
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
        self.n_disturbances = cfg.disturbance_states
        self.n_parameters = cfg.parameter_states
        # 2N robot states, M inputs; the augmented states (disturbances, parameter errors) after
        self._n_state, self._n_inputs = cfg.params.state_dim, cfg.params.input_dim
        if (self.n_disturbances or self.n_parameters) and cfg.params.robot != 'paper':
            raise FilterInputError('disturbance / parameter states are built for the paper '
                                   f'robot only, not for {cfg.params.robot!r}')
        self._n = self._n_state + self.n_disturbances + self.n_parameters
        self._eye = np.eye(self._n)
        self._eye.setflags(write=False)
        self._C = measurement_matrix(cfg.measured_indices, self._n)
        self._C.setflags(write=False)
        self._m = self._C.shape[0]
        self._measured = _index(cfg.measured_indices)
        self._phi_method = cfg.phi_method
        self._substeps = cfg.substeps
        self._margin = cfg.existence_margin
        self._Q, self._R, self._W, self._theta = cfg.Q, cfg.R, cfg.W, cfg.theta
        self._R_inv = np.linalg.inv(self._R)
        self._refresh()
        self._kernel = None     # the compiled step (the backend when built; taylor2 only)
        self._basis = (None,)   # (params, k0, K) of the compiled augmented step
        if _kernels.is_compiled() and cfg.phi_method == 'taylor2' and cfg.params.robot == 'paper':
            # (the compiled step has the paper's hand model built in)
            from . import filter_kernel
            self._kernel = filter_kernel
            filter_kernel.warm_up(HInfinityKalmanFilter, cfg)
        self.step_count = 0
        self.n_missing = 0
        self.n_theta_fallbacks = 0
        self.n_resets = 0
        self.K: Optional[np.ndarray] = None
        self.last_info: Optional[UpdateInfo] = None
        self.health = FilterHealth.OK
        self.reset()

    # --------------------------------------------------------------------------- tuning
    def _retune(self, **tuning) -> None:
        """Take new ``Q, R, W`` or ``theta``: validated by :meth:`FilterConfig.replace` (the one
        validation of the tuning), then the caches rebuilt."""
        self.config = self.config.replace(**tuning)
        self._Q, self._R, self._W = self.config.Q, self.config.R, self.config.W
        self._theta = self.config.theta
        self._R_inv = np.linalg.inv(self._R)
        self._refresh()

    def _refresh(self) -> None:
        r"""Rebuild the matrices the step uses from ``Q, R, W, theta`` (after any of them changes).

        ``H0 = C^T R^-1 C`` and ``H(t) = H0 - t W``, so that ``N(t) = I + L^T H(t) L``
        (module docstring) costs two products; ``_H`` stacks the ``H`` of the existence check
        (at ``theta / (1 - margin)``) and of the step. ``F`` is a factor ``F^T F = Q`` with one
        row per non-zero eigenvalue, so that ``Q_d = (sqrt(dt) F M^T)^T (sqrt(dt) F M^T)``.
        """
        extra = (self.n_disturbances, self.n_parameters)
        C, R_inv, theta = self._C, self._R_inv, self._theta
        W = block_diagonal(self._W, 0.0, 0.0, *extra)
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
        Q = block_diagonal(self._Q, self.config.disturbance_Q, self.config.parameter_Q, *extra)
        self._Q_augmented = Q
        if np.count_nonzero(Q - np.diag(Q.diagonal())) == 0:
            q = Q.diagonal()
            F = np.diag(np.sqrt(q))[q > 0.0]
        else:
            lam, V = np.linalg.eigh(Q)
            keep = lam > 0.0
            F = np.sqrt(lam[keep])[:, np.newaxis] * V[:, keep].T
        self._Q_factor = F
        n = self._n
        self._gram = np.empty((n + F.shape[0], n))                 # [Z Phi^T; sqrt(dt) F M^T]
        self._gram_top, self._gram_bottom = self._gram[:n], self._gram[n:]
        self._factor_dt = math.nan                                  # dt of _Q_factor_dt
        self._Q_factor_dt = F

    @property
    def C(self) -> np.ndarray:
        """Measurement matrix ``C`` (m, n), read-only."""
        return self._C

    Q = _tuning('Q', 'Continuous-time process-noise intensity (6, 6).')
    R = _tuning('R', "Measurement-noise covariance (m, m) [rad^2]; setting it recomputes R's "
                'inverse.')
    W = _tuning('W', 'H-infinity weight (6, 6), PSD.')
    theta = _tuning('theta', 'H-infinity level, >= 0.')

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
        With augmented states, an ``x0`` / ``P0`` of the 6 states is extended
        (:func:`~.disturbance_model.augmented_start`); (n,) and (n, n) are taken as they are.

        Raises
        ------
        FilterInputError
            If ``x0`` or ``P0`` has the wrong shape or non-finite entries.
        """
        x = self.config.x0 if x0 is None else np.asarray(x0, dtype=float)
        P = self.config.P0 if P0 is None else np.asarray(P0, dtype=float)
        n = self._n
        if n != self._n_state:            # (the augmented states are the paper robot's only)
            x, P = augmented_start(x, P, self.config.disturbance_P0, self.config.parameter_P0,
                                   self.n_disturbances, self.n_parameters)
        if x.shape != (n,) or not np.isfinite(x).all():
            raise FilterInputError(f'x0 must be a finite ({n},) vector, got {x!r}')
        if P.shape != (n, n) or not np.isfinite(P).all():
            raise FilterInputError(f'P0 must be a finite ({n}, {n}) matrix')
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
        if u.shape != (self._n_inputs,) or not np.isfinite(u).all():
            raise FilterInputError(f'u must be a finite ({self._n_inputs},) vector [N m], got {u!r}')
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
        if dt != self._factor_dt:
            self._Q_factor_dt = math.sqrt(dt) * self._Q_factor
            self._factor_dt = dt
        if self._kernel is not None:
            Z = self._P_factor
            covariance = (self._P, self._P if Z is None else Z, Z is not None)
            if self._n == self._n_state:
                code, x_pred, P_pred = self._kernel.predict(
                    _dyn_array(self.params), x, u, dt, self._substeps, *covariance, self._Q,
                    self._Q_factor_dt)
            else:
                if self._basis[0] is not self.params:     # a new model (a hand-over): its basis
                    self._basis = (self.params, *coefficient_basis(self.params))
                code, x_pred, P_pred = self._kernel.predict_augmented(
                    *self._basis[1:], x, u, dt, self._substeps, self.n_disturbances,
                    self.n_parameters, *covariance, self._Q_augmented, self._Q_factor_dt)
            if code != self._kernel.OK:
                return self._diverged()
            self.x, self.P = x_pred, P_pred
            self.health = FilterHealth.OK
            return self.health
        eye = self._eye
        try:
            if self._n != self._n_state:
                x_pred, A = augmented_prediction(x, u, dt, self.params, self._substeps,
                                                 self.n_disturbances, self.n_parameters)
            else:
                x_pred = rk4_step(x, u, dt, self.params, self._substeps)
                A, _ = linearize(x, u, self.params)                  # at the posterior (x, u)
            Ad = A * dt
            M = eye + 0.5 * Ad                                       # shared by Phi and Q_d
            if self._phi_method == 'taylor2':
                Phi = eye + Ad @ M                                   # I + A dt + (A dt)^2 / 2
            else:
                Phi = scipy.linalg.expm(Ad)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            # e.g. the model overflowing on a runaway estimate
            return self._diverged()
        Z = self._P_factor
        if Z is None:
            L = chol_lower(self._P)
            Z = None if L is None else L.T
        if Z is None:                                                # P not definite: plain form
            P_pred = Phi @ self._P @ Phi.T + dt * (M @ self._Q_augmented @ M.T)
            P_pred = 0.5 * (P_pred + P_pred.T)
        else:
            S = self._gram
            np.matmul(Z, Phi.T, out=self._gram_top)
            np.matmul(self._Q_factor_dt, M.T, out=self._gram_bottom)
            P_pred = S.T @ S
        if not _finite(x_pred, P_pred):
            return self._diverged()
        self.x, self.P = x_pred, P_pred
        self.health = FilterHealth.OK
        return self.health

    @property
    def state(self) -> np.ndarray:
        """The robot's state estimate (6,) [rad, rad/s]: ``x`` without the disturbances."""
        return self.x[:self._n_state] if self._n != self._n_state else self.x

    @property
    def state_covariance(self) -> np.ndarray:
        """Covariance (6, 6) of :attr:`state`."""
        return self._P[:self._n_state, :self._n_state] if self._n != self._n_state else self._P

    @property
    def disturbance(self) -> np.ndarray:
        """Estimated joint torque disturbances ``d`` (3,) [N m]; zeros without them."""
        return self.x[self._n_state:self._n_state + 3] if self.n_disturbances else np.zeros(3)

    @property
    def parameter_errors(self) -> np.ndarray:
        """Estimated relative errors (6,) of ``(m1, m2, m3, I1, I2, I3)``; zeros without them."""
        return self.x[self._n_state + self.n_disturbances:] if self.n_parameters else np.zeros(6)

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
        if measurement_missing(y):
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
        L = None
        if self._kernel is None:
            L = chol_lower(self._P)                                       # P^- = L L^T
            if L is None:
                self.last_info = _NOT_COMPUTED
                return self._diverged()
        innovation = y - x[self._measured]                           # rad
        distance = math.nan
        # S = C P^- C^T + R >= R, so d^2 <= |nu|^2 / lambda_min(R): the exact distance is only
        # needed when that cheap bound exceeds the gate (|nu| > gate sqrt(lambda_min(R)): 1 rad
        # with the defaults)
        if gate < math.inf and (innovation @ innovation) * self._R_inv_norm > gate * gate:
            if L is None:
                L = chol_lower(self._P)
                if L is None:
                    self.last_info = _NOT_COMPUTED
                    return self._diverged()
            distance = _mahalanobis(L[self._measured], self._R, innovation)
            if not distance <= gate:
                self.last_info = UpdateInfo(FilterHealth.NO_MEASUREMENT, math.nan, None,
                                            innovation, distance, True)
                self.health = FilterHealth.NO_MEASUREMENT
                return self.health
        if self._kernel is not None:
            return self._update_compiled(x, innovation, distance)
        N = L.T @ (self._H @ L)
        N += self._eye
        health = FilterHealth.OK
        theta_used = self._theta
        U = None
        if not self._check or _definite_in_place(N[0]):
            U = _upper_factor_in_place(N[-1])                        # N = L^T M L = U^T U
        if U is None:
            health = FilterHealth.THETA_FALLBACK
            theta_used = 0.0
            U = _upper_factor_in_place(L.T @ (self._H0[0] @ L) + self._eye)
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

    def _update_compiled(self, x: np.ndarray, innovation: np.ndarray,
                         distance: float) -> FilterHealth:
        """The rest of :meth:`_update` on the compiled kernel (:func:`.filter_kernel.update`)."""
        kernel = self._kernel
        code, fallback, x_post, P_post, Z, K = kernel.update(
            x, self._P, innovation, self._H, self._H0[0], self._check, self._CtRinv)
        if code == kernel.NOT_DEFINITE:
            self.last_info = _NOT_COMPUTED
            return self._diverged()
        health = FilterHealth.THETA_FALLBACK if fallback else FilterHealth.OK
        self.last_info = UpdateInfo(health, 0.0 if fallback else self._theta, K, innovation,
                                    distance, False)
        if code != kernel.OK:
            return self._diverged()
        if fallback:
            self.n_theta_fallbacks += 1
        self.x, self.K = x_post, K
        self._P, self._P_factor = P_post, Z
        self.health = health
        return health

    def step(self, y: Optional[np.ndarray], u: np.ndarray, dt: float) -> np.ndarray:
        """One sample: :meth:`update` with ``y``, then :meth:`predict` with ``u`` over ``dt``.

        Returns
        -------
        ndarray (n,)
            The *posterior* estimate at the measurement instant (a copy), i.e. the value to feed
            the controller that computes ``u``. ``health`` holds the worse of the two outcomes.
        """
        h_update = self.update(y)
        x_post = self.x.copy()
        h_predict = self.predict(u, dt)
        self.health = max(h_update, h_predict)
        return x_post
