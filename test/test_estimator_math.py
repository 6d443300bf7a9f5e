"""The H-infinity filter's equations (paper eqs. 74-75) against independent textbook forms."""

import math

import numpy as np
import pytest
import scipy.linalg

from brachiation_model import paper, RobotParams, equilibrium_torque, linearize, rk4_step
from brachiation_estimator import (
    FilterConfig, FilterHealth, FilterInputError, HInfinityKalmanFilter, discretize_jacobian,
    discretize_process_noise, hinf_predict, hinf_update, measurement_matrix)
from brachiation_estimator.hinf_recursion import van_loan_discretization as van_loan
from conftest import hinf_update_condition as update_condition, roundoff_bound

SETPOINT_1 = np.array(paper.SETPOINT_1)
C = measurement_matrix()
W_RATES = np.diag([0.0, 1.0, 0.0, 1.0, 0.0, 1.0])
DT = 1e-3  # s


def rel(a, b):
    """Relative Frobenius difference."""
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(np.linalg.norm(b), 1e-300)


def random_spd(rng, n=6, scale=None):
    """A random SPD matrix with a moderate condition number (~1e3)."""
    Qm, _ = np.linalg.qr(rng.standard_normal((n, n)))
    eig = np.logspace(-3, 0, n) if scale is None else scale
    return Qm @ np.diag(eig) @ Qm.T


def textbook_kf_update(x, P, y, R):
    """Standard (extended) Kalman measurement update, written out independently."""
    S = C @ P @ C.T + R
    K = P @ C.T @ np.linalg.inv(S)
    return x + K @ (y - C @ x), (np.eye(6) - K @ C) @ P, K


def paper_update(x, P, y, R, W, theta):
    """Eq. 74 exactly as printed, with explicit inverses."""
    R_inv = np.linalg.inv(R)
    D = np.linalg.inv(np.eye(6) - theta * W @ P + C.T @ R_inv @ C @ P)
    K = P @ D @ C.T @ R_inv
    return x + K @ (y - C @ x), P @ D, K


def _used(info):
    """The theta an update actually used (0 after a fallback or without a measurement)."""
    return info.theta_used if info.theta_used > 0.0 else 0.0


def theta_limit(P, R, W):
    """Largest theta with P^-1 - theta W + C^T R^-1 C > 0 (generalized eigenproblem)."""
    M0 = np.linalg.inv(P) + C.T @ np.linalg.inv(R) @ C
    return 1.0 / scipy.linalg.eigh(W, M0, eigvals_only=True).max()


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


# --------------------------------------------------------------------------- measurement update
@pytest.mark.parametrize('trial', range(5))
def test_theta_zero_is_the_kalman_update(trial):
    rng = np.random.default_rng([1234, trial])              # five different problems
    x = rng.standard_normal(6)
    P = random_spd(rng)
    R = random_spd(rng, 3, scale=np.array([1e-6, 4e-6, 1e-5]))
    y = C @ x + 1e-3 * rng.standard_normal(3)
    x_kf, P_kf, K_kf = textbook_kf_update(x, P, y, R)
    x_h, P_h, info = hinf_update(x, P, y, R, W_RATES, 0.0)
    assert info.health == FilterHealth.OK and info.theta_used == 0.0
    # two algorithms (congruence form vs S^-1 form): equal up to their round-off, about
    # 1e-12..7e-12 here against a bound of 1e-9..5e-9 (condition 7e4..5e5)
    tol = roundoff_bound(update_condition(P, R))
    assert rel(K_kf, info.K) < tol, 'gain differs from the Kalman gain'
    assert rel(x_kf, x_h) < tol, 'state update differs from the Kalman filter'
    # the H-infinity form's P update is P^- D; equal to (I - K C) P^- at theta = 0
    assert rel(P_kf, P_h) < tol, 'P^- D differs from (I - K C) P^-'
    assert np.array_equal(P_h, P_h.T), 'posterior covariance must be exactly symmetric'


@pytest.mark.parametrize('frac', [0.1, 0.5, 0.9])
def test_update_equals_printed_eq_74(rng, frac):
    """The congruence form L (L^T M L)^-1 L^T is the paper's P^- D, and K = P^- D C^T R^-1."""
    x = rng.standard_normal(6)
    P = random_spd(rng)
    R = np.diag([1e-6, 2e-6, 3e-6])
    y = C @ x + 1e-3 * rng.standard_normal(3)
    theta = frac * theta_limit(P, R, W_RATES)
    x_p, P_p, K_p = paper_update(x, P, y, R, W_RATES, theta)
    x_h, P_h, info = hinf_update(x, P, y, R, W_RATES, theta)
    assert info.health == FilterHealth.OK and info.theta_used == theta
    # explicit inverse (condition 8e5..6e6) vs congruence form: up to 4e-11 seen, bound 1e-8..8e-8
    tol = roundoff_bound(update_condition(P, R, W=W_RATES, theta=theta))
    assert rel(K_p, info.K) < tol
    assert rel(x_p, x_h) < tol
    assert rel(P_p, P_h) < tol
    # theta > 0 is more conservative than the Kalman filter: P_hinf - P_kf is PSD
    _, P_kf, _ = textbook_kf_update(x, P, y, R)
    assert np.linalg.eigvalsh(P_h - P_kf).min() > -tol * np.linalg.norm(P_kf)


def test_existence_failure_falls_back_to_theta_zero(rng):
    x = rng.standard_normal(6)
    P = random_spd(rng)
    R = np.diag([1e-6, 1e-6, 1e-6])
    y = C @ x
    limit = theta_limit(P, R, W_RATES)
    x_h, P_h, info = hinf_update(x, P, y, R, W_RATES, 1e3 * limit)   # "theta huge"
    assert info.health == FilterHealth.THETA_FALLBACK, 'existence failure must be reported'
    assert info.theta_used == 0.0
    x0, P0, _ = hinf_update(x, P, y, R, W_RATES, 0.0)
    np.testing.assert_array_equal(x_h, x0)
    np.testing.assert_array_equal(P_h, P0)
    assert np.isfinite(P_h).all() and np.linalg.eigvalsh(P_h).min() > 0.0


def test_existence_margin_checks_at_inflated_theta(rng):
    P = random_spd(rng)
    R = np.diag([1e-6, 1e-6, 1e-6])
    x = rng.standard_normal(6)
    limit = theta_limit(P, R, W_RATES)
    _, _, bare = hinf_update(x, P, C @ x, R, W_RATES, 0.95 * limit)
    _, _, margin = hinf_update(x, P, C @ x, R, W_RATES, 0.95 * limit, existence_margin=0.1)
    assert bare.health == FilterHealth.OK, 'below the limit the bare condition holds'
    assert margin.health == FilterHealth.THETA_FALLBACK, '0.95 limit / 0.9 > limit must fail'
    _, _, ok = hinf_update(x, P, C @ x, R, W_RATES, 0.85 * limit, existence_margin=0.1)
    assert ok.health == FilterHealth.OK


@pytest.mark.parametrize('y', [None, [np.nan, 0.1, 0.2], [0.1, np.nan, np.nan]])
def test_missing_measurement_skips_update(rng, y):
    x = rng.standard_normal(6)
    P = random_spd(rng)
    x_h, P_h, info = hinf_update(x, P, y, np.eye(3) * 1e-6, W_RATES, 1.0)
    assert info.health == FilterHealth.NO_MEASUREMENT
    assert info.K is None
    np.testing.assert_array_equal(x_h, x)
    np.testing.assert_array_equal(P_h, P)


def test_update_reports_divergence_on_non_finite_input(rng):
    x = rng.standard_normal(6)
    P = random_spd(rng)
    P[1, 2] = P[2, 1] = np.nan
    _, _, info = hinf_update(x, P, C @ x, np.eye(3) * 1e-6, W_RATES, 0.0)
    assert info.health == FilterHealth.DIVERGED
    P = random_spd(rng)
    x[3] = np.inf
    _, _, info = hinf_update(x, P, np.zeros(3), np.eye(3) * 1e-6, W_RATES, 0.0)
    assert info.health == FilterHealth.DIVERGED


def test_update_rejects_bad_shapes(rng):
    P = random_spd(rng)
    with pytest.raises(FilterInputError):
        hinf_update(np.zeros(6), P, np.zeros(2), np.eye(3), W_RATES, 0.0)
    with pytest.raises(FilterInputError):
        hinf_update(np.zeros(6), P, np.zeros(3), np.eye(2), W_RATES, 0.0)
    with pytest.raises(FilterInputError):
        hinf_update(np.zeros(6), P, np.zeros(3), np.eye(3), W_RATES, -1.0)


# --------------------------------------------------------------------------- time update


def setpoint_state(offset=0.0, rates=(0.0, 0.0, 0.0)):
    x = np.zeros(6)
    x[[0, 2, 4]] = SETPOINT_1 + offset
    x[[1, 3, 5]] = rates
    return x


@pytest.mark.parametrize('x', [setpoint_state(), setpoint_state(0.3, (3.0, -4.0, 6.0)),
                               np.array([math.pi / 2, 8.0, 0.5, -8.0, -1.0, 10.0])])
def test_discretization_error_is_small_at_1khz(x):
    params = RobotParams()
    u = equilibrium_torque(SETPOINT_1, params)
    A, _ = linearize(x, u, params)
    Q = np.diag([1e-8, 1.0] * 3)
    Phi_exact, Qd_exact = van_loan(A, Q, DT)
    np.testing.assert_allclose(discretize_jacobian(A, DT, 'expm'), Phi_exact, rtol=0, atol=1e-13)
    err_phi = rel(discretize_jacobian(A, DT, 'taylor2'), Phi_exact)
    bound = np.linalg.norm(A * DT, 2) ** 3 / 6 * 1.1       # third-order remainder
    assert err_phi <= max(bound, 1e-15), f'Phi error {err_phi:.2e} > {bound:.2e}'
    assert err_phi < 1e-5, f'Phi error {err_phi:.2e}'
    Qd = discretize_process_noise(A, Q, DT)
    # relative error O(|A| dt) on the rate block; the angle block is q dt^3/4 vs q dt^3/3
    rate_idx = np.ix_([1, 3, 5], [1, 3, 5])
    assert rel(Qd[rate_idx], Qd_exact[rate_idx]) < 0.01
    assert np.linalg.eigvalsh(Qd).min() >= -1e-20, 'Q_d must be PSD'


def test_predict_propagates_the_nonlinear_model():
    params = RobotParams()
    x = setpoint_state(0.1, (0.5, -0.5, 0.3))
    u = equilibrium_torque(SETPOINT_1, params)
    P = np.diag([1e-6, 1e-3] * 3)
    Q = np.diag([1e-8, 1.0] * 3)
    x_pred, P_pred = hinf_predict(x, P, u, DT, params, Q)
    np.testing.assert_array_equal(x_pred, rk4_step(x, u, DT, params))
    A, _ = linearize(x, u, params)
    Phi = discretize_jacobian(A, DT)
    np.testing.assert_allclose(P_pred, Phi @ P @ Phi.T + discretize_process_noise(A, Q, DT),
                               rtol=1e-13, atol=1e-20)
    np.testing.assert_array_equal(P_pred, P_pred.T)
    # The printed x(k+1) = A x + B u (read as x + dt (A x + B u), the linear model without the
    # affine offset f(x*, u*) - A x* - B u*) is wrong by dt |offset|; RK4 is exact to ~1e-15.
    x_exact = rk4_step(x, u, DT, params, substeps=20)
    A, B = linearize(x, u, params)
    x_paper = x + DT * (A @ x + B @ u)
    err_paper = np.linalg.norm(x_paper - x_exact)
    err_rk4 = np.linalg.norm(x_pred - x_exact)
    assert err_rk4 < 1e-12
    assert err_paper > 1e-3, f'printed propagation error {err_paper:.2e} rad(/s) per step'


def test_ekf_and_theta_zero_filter_agree_over_a_run():
    """Several full cycles: theta = 0 class == textbook EKF (update + the same prediction)."""
    params = RobotParams()
    cfg = FilterConfig.paper(theta=0.0)
    filt = HInfinityKalmanFilter(cfg)
    u = equilibrium_torque(SETPOINT_1, params)
    x_plant = setpoint_state(0.1, (0.5, -0.5, 0.3))
    filt.reset(setpoint_state(0.1))
    x_kf, P_kf = filt.x.copy(), filt.P.copy()
    rng = np.random.default_rng(7)
    for _ in range(200):
        y = x_plant[[0, 2, 4]] + 1e-3 * rng.standard_normal(3)
        tol = roundoff_bound(update_condition(P_kf, cfg.R))     # ~1e-9: the condition is ~1e4
        assert filt.update(y) == FilterHealth.OK
        x_kf, P_kf, _ = textbook_kf_update(x_kf, P_kf, y, cfg.R)
        assert rel(filt.x, x_kf) < tol          # 2e-14 seen (P: 1e-13)
        assert rel(filt.P, P_kf) < tol
        filt.predict(u, DT)
        A, _ = linearize(x_kf, u, params)
        Phi = discretize_jacobian(A, DT)
        x_kf = rk4_step(x_kf, u, DT, params)
        P_kf = Phi @ P_kf @ Phi.T + discretize_process_noise(A, cfg.Q, DT)
        x_plant = rk4_step(x_plant, u, DT, params)


# --------------------------------------------------------------------------- class == functions
def test_class_and_pure_functions_agree():
    params = RobotParams()
    cfg = FilterConfig.paper()
    filt = HInfinityKalmanFilter(cfg)
    u = equilibrium_torque(SETPOINT_1, params)
    x_plant = setpoint_state(0.1, (0.5, -0.5, 0.3))
    x0 = setpoint_state(0.1)
    filt.reset(x0)
    x, P = x0.copy(), cfg.P0.copy()
    rng = np.random.default_rng(3)
    healths = set()
    for k in range(300):
        y = x_plant[[0, 2, 4]] + 1e-3 * rng.standard_normal(3)
        if k % 50 == 25:
            y = None
        P_prior = P
        health = filt.update(y)
        x, P, info = hinf_update(x, P, y, cfg.R, cfg.W, cfg.theta,
                                 existence_margin=cfg.existence_margin)
        # the class's Gram-form predict and cached H are other algorithms than the functions':
        # 4e-14 seen, bound ~1e-9 (condition ~1e4)
        tol = roundoff_bound(update_condition(P_prior, cfg.R, W=cfg.W, theta=_used(info)))
        assert health == info.health
        healths.add(health)
        assert rel(filt.x, x) < tol and rel(filt.P, P) < tol
        filt.predict(u, DT)
        x, P = hinf_predict(x, P, u, DT, params, cfg.Q)
        assert rel(filt.x, x) < tol and rel(filt.P, P) < tol
        x_plant = rk4_step(x_plant, u, DT, params)
    assert FilterHealth.NO_MEASUREMENT in healths and FilterHealth.OK in healths
    assert filt.step_count == 300 and filt.n_missing == 6


_Q_FULL = np.diag([1e-6, 1.0, 1e-6, 0.5, 1e-6, 2.0])
_Q_FULL[1, 3] = _Q_FULL[3, 1] = 0.3


@pytest.mark.parametrize('fields', [
    {'existence_margin': 0.0},                          # one N, no separate check
    {'theta': 0.0},                                      # the Kalman filter
    {'theta': 1e9},                                      # fallback every step
    {'Q': _Q_FULL},                                      # non-diagonal Q: eigen-factor
    {'Q': (0.0, 1.0, 0.0, 1.0, 0.0, 1.0)},               # singular Q: fewer factor rows
    {'measured_indices': (0, 4), 'R': 1e-6},             # not all angles: C has 2 rows
    {'measured_indices': (4, 0, 2)},                     # unordered: list indexing, not a slice
    {'phi_method': 'expm'},
])
def test_fast_class_path_matches_the_pure_functions(fields):
    """The class's cached/Gram-form recursion equals the textbook-shaped functions up to
    round-off (3e-13 seen, bound :func:`conftest.roundoff_bound` of the update's condition)."""
    params = RobotParams()
    cfg = FilterConfig.paper(**fields)
    idx = list(cfg.measured_indices)
    filt = HInfinityKalmanFilter(cfg)
    u = equilibrium_torque(SETPOINT_1, params) + [3.0, -2.0]
    x_plant = setpoint_state(0.1, (0.5, -0.5, 0.3))
    x = setpoint_state(0.1)
    filt.reset(x)
    P = cfg.P0.copy()
    rng = np.random.default_rng(5)
    for k in range(200):
        y = x_plant[idx] + 1e-3 * rng.standard_normal(len(idx))
        P_prior = P
        health = filt.update(y)
        x, P, info = hinf_update(x, P, y, cfg.R, cfg.W, cfg.theta, C=cfg.C,
                                 existence_margin=cfg.existence_margin)
        tol = roundoff_bound(update_condition(P_prior, cfg.R, C=cfg.C, W=cfg.W,
                                              theta=_used(info)))
        assert health == info.health
        assert rel(filt.x, x) < tol and rel(filt.P, P) < tol, k
        filt.predict(u, DT)
        x, P = hinf_predict(x, P, u, DT, params, cfg.Q, phi_method=cfg.phi_method)
        assert rel(filt.x, x) < tol and rel(filt.P, P) < tol, k
        x_plant = rk4_step(x_plant, u, DT, params)


def test_predict_without_a_definite_covariance_uses_the_plain_form():
    filt = HInfinityKalmanFilter(FilterConfig.paper())
    P = np.diag([1e-2, 2e-2, 1e-2, 2e-2, 1e-2, 0.0])         # PSD, not definite: no Cholesky
    filt.reset(setpoint_state(0.0), P)
    u = equilibrium_torque(SETPOINT_1, RobotParams())
    assert filt.predict(u, DT) == FilterHealth.OK
    x, P_ref = hinf_predict(setpoint_state(0.0), P, u, DT, RobotParams(), filt.Q)
    assert rel(filt.P, P_ref) < 1e-15 and rel(filt.x, x) < 1e-15


def test_tuning_assignment_refreshes_the_cached_matrices():
    a, b = HInfinityKalmanFilter(FilterConfig.paper()), HInfinityKalmanFilter(FilterConfig.paper(theta=3.0, R=4e-6, Q=0.5))
    a.theta, a.R, a.Q = 3.0, 4e-6, 0.5
    y = SETPOINT_1 + 1e-3
    for flt in (a, b):
        flt.reset(setpoint_state(0.0))
        flt.update(y)
        flt.predict([0.0, 0.0], DT)
        flt.update(y)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.P, b.P)


def printed_predict(x, P, u, dt, params, Q):
    """Eq. 75 with the module's two documented choices, written out here from the equations:
    x^- = RK4(x, u, dt), P^- = Phi P Phi^T + Q_d, Phi = I + A dt + (A dt)^2 / 2,
    Q_d = dt (I + A dt / 2) Q (I + A dt / 2)^T, A = df/dx at (x, u)."""
    A, _ = linearize(x, u, params)
    half = np.eye(6) + 0.5 * A * dt
    Phi = np.eye(6) + A * dt + 0.5 * (A * dt) @ (A * dt)
    return rk4_step(x, u, dt, params), Phi @ P @ Phi.T + dt * half @ Q @ half.T


@pytest.mark.parametrize('theta', [FilterConfig.paper().theta, 60.0])
def test_the_filter_class_is_the_printed_recursion_step_by_step(theta):
    """An independent check of the class's fast path (cached H, stacked existence check, Gram-
    form prediction; otherwise it is compared only with hinf_update / hinf_predict, its own
    reference copy): at every step of a run, its update equals eq. 74 with explicit inverses at
    the theta the existence condition P^-1 - theta/(1 - margin) W + C^T R^-1 C > 0, evaluated
    here by its eigenvalues, allows (theta = 60 starts above the limit: fallbacks, then OK), and
    its prediction equals eq. 75 written out (:func:`printed_predict`)."""
    params = RobotParams()
    cfg = FilterConfig.paper(theta=theta)
    filt = HInfinityKalmanFilter(cfg)
    u = equilibrium_torque(SETPOINT_1, params) + [2.0, -1.0]
    x_plant = setpoint_state(0.1, (0.5, -0.5, 0.3))
    filt.reset(setpoint_state(0.1))
    rng = np.random.default_rng(11)
    healths = []
    for k in range(150):
        y = x_plant[[0, 2, 4]] + 1e-3 * rng.standard_normal(3)
        x_prior, P_prior = filt.x.copy(), filt.P.copy()
        healths.append(filt.update(y))
        check = (np.linalg.inv(P_prior) - theta / (1 - cfg.existence_margin) * cfg.W
                 + C.T @ np.linalg.inv(cfg.R) @ C)
        eigs = np.linalg.eigvalsh(check)
        if abs(eigs[0]) > 1e-9 * np.abs(eigs).max():    # not on the boundary itself
            expected = FilterHealth.OK if eigs[0] > 0 else FilterHealth.THETA_FALLBACK
            assert healths[-1] == expected, (k, eigs[0])
        theta_used = theta if healths[-1] == FilterHealth.OK else 0.0
        x_p, P_p, _ = paper_update(x_prior, P_prior, y, cfg.R, cfg.W, theta_used)
        tol = roundoff_bound(update_condition(P_prior, cfg.R, W=cfg.W, theta=theta_used))
        assert rel(filt.x, x_p) < tol and rel(filt.P, P_p) < tol, k
        x_post, P_post = filt.x.copy(), filt.P.copy()
        filt.predict(u, DT)
        x_m, P_m = printed_predict(x_post, P_post, u, DT, params, cfg.Q)
        assert rel(filt.x, x_m) < tol and rel(filt.P, P_m) < tol, k
        x_plant = rk4_step(x_plant, u, DT, params)
    assert FilterHealth.OK in healths
    if theta == 60.0:
        assert healths[0] == FilterHealth.THETA_FALLBACK, 'theta = 60 starts above the limit'
