"""Estimation accuracy on simulated runs (plant = RK4 of the model, 1 kHz angle samples).

Printed numbers (run with ``-s``) are the ones quoted in docs/estimator.md.
"""

import math

import numpy as np
import pytest

from brachiation_model import ANGLE_INDICES, RATE_INDICES, RobotParams, equilibrium_torque
from brachiation_estimator import FilterConfig, FilterHealth
from brachiation_experiments.estimation_study import rmse, run_estimation
from brachiation_model.paper import SETPOINT_1

DT = 1e-3          # s, sample period
NOMINAL = RobotParams()
HEAVY = NOMINAL.scaled(inertia_scale=(1.3, 1.3, 1.3))   # +30 % inertia plant
SP = np.array(SETPOINT_1)
U_EQ = np.asarray(equilibrium_torque(SP, NOMINAL))
KP, KD = 40.0, 10.0   # N m/rad, N m s/rad: a plain PD on the estimate (closed-loop-like run)


def pd_on_estimate(_t, x_hat):
    """u = G(setpoint) + Kp (theta_d - theta_hat) - Kd dtheta_hat, joints 1 and 2."""
    return U_EQ + KP * (SP[:2] - x_hat[[0, 2]]) - KD * x_hat[[1, 3]]


def offset_start(rates=(0.5, -0.5, 0.3)):
    """Plant start: 0.1 rad off setpoint 1, with rates the filter does not know."""
    x = np.zeros(6)
    x[list(ANGLE_INDICES)] = SP + 0.1
    x[list(RATE_INDICES)] = rates
    return x


HANGING = np.array([math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])


def report(name, run):
    ang, rate = rmse(run, 1.0, ANGLE_INDICES), rmse(run, 1.0, RATE_INDICES)
    print(f'\n{name}: RMSE after 1 s angles {ang:.3e} rad, rates {rate:.3e} rad/s; '
          f'health counts {np.bincount(run.health, minlength=4).tolist()}')
    return ang, rate


@pytest.mark.parametrize('name, settle, bound', [('mismatch', 1.0, 2e-3), ('default', 0.1, 1e-3)])
def test_rates_converge_noise_free_held_torque(name, settle, bound):
    """Paper setpoint 1, start 0.1 rad off it with unknown rates, held equilibrium torque (the
    robot swings). Measured, noise-free: the default, the paper's filter (Q_rate = 1, R = 1e-6,
    theta = 10), is within 1e-3 rad/s after 10 ms and exact after; the ``mismatch`` filter's
    lower rate bandwidth (Q_rate = 1e-2, R = 1e-5) takes 0.55 s, and its mass / inertia error
    states, pushed by the unknown start, keep a rate error of up to 1.44e-3 rad/s (RMSE
    5.3e-4) after 1 s."""
    cfg = FilterConfig() if name == 'default' else FilterConfig.mismatch()
    run = run_estimation(cfg, NOMINAL, offset_start(), U_EQ, DT, 3000)
    ang, rate = report(f'{name}: held torque, noise-free', run)
    assert rate <= 1e-3 and ang <= 1e-4
    err = np.abs(run.x_hat - run.x_true)[:, list(RATE_INDICES)].max(axis=1)
    t_conv = run.t[np.argmax(err < 1e-3)]
    print(f'rate error < 1e-3 rad/s after {1e3 * t_conv:.0f} ms (initial error 0.5 rad/s), '
          f'max after {settle:g} s {err[run.t >= settle].max():.3g} rad/s')
    assert t_conv < settle and np.all(err[run.t >= settle] < bound)
    assert np.all(run.health == FilterHealth.OK)


def test_default_tuning_closed_loop_like_run():
    """PD on the estimate from hanging down to setpoint 1 (rates up to ~8 rad/s), noise-free."""
    run = run_estimation(FilterConfig(), NOMINAL, HANGING, pd_on_estimate, DT, 5000)
    ang, rate = report('closed-loop-like PD, noise-free', run)
    ang_all, rate_all = rmse(run, 0.0, ANGLE_INDICES), rmse(run, 0.0, RATE_INDICES)
    print(f'whole run: angles {ang_all:.3e} rad, rates {rate_all:.3e} rad/s; '
          f'max |rate| {np.abs(run.x_true[:, list(RATE_INDICES)]).max():.2f} rad/s')
    assert ang_all <= 1e-4 and rate_all <= 1e-3
    assert np.abs(run.x_true[-1, list(ANGLE_INDICES)] - SP).max() < 0.05, 'PD reached setpoint'


def test_rate_rmse_with_angle_noise():
    """sigma = 1e-3 rad on every angle. Bounds:

    * the filter's own predicted standard deviation sqrt(mean P_rate): with an exact model and
      only the measurement noise it was told about, the true error covariance is below P
      (P also carries the process noise Q that this plant does not have);
    * 1/10 of the error of differentiating the measurements, sqrt(2) sigma / Ts = 1.41 rad/s;
    * the angle error must be below the raw measurement noise.
    """
    sigma = 1e-3
    run = run_estimation(FilterConfig(), NOMINAL, offset_start(), U_EQ, DT, 5000,
                         noise_std=sigma, seed=42)
    ang, rate = report('held torque, sigma = 1e-3 rad', run)
    sel = run.t >= 1.0
    predicted = math.sqrt(run.P_diag[sel][:, list(RATE_INDICES)].mean())
    naive = math.sqrt(2.0) * sigma / DT
    print(f'filter-predicted rate std {predicted:.3e} rad/s; finite differences {naive:.2f} rad/s')
    assert rate <= predicted
    assert rate <= 0.1 * naive
    assert ang < sigma
    assert np.all(run.health[sel] == FilterHealth.OK)


@pytest.mark.slow
def test_larger_theta_is_more_robust_to_inertia_mismatch():
    """Plant +30 % inertia, filter nominal; closed-loop-like PD run, noise-free angles.

    The mismatch is an unmodelled acceleration; theta > 0 inflates the rate covariance (more so
    where it is already large), which raises the gain and shrinks the bias. Same Q, R, W.
    """
    theta_big = 20.0    # ~0.6 of the steady-state existence limit (~31) at setpoint 1
    runs = {}
    for theta in (0.0, theta_big):
        cfg = FilterConfig.paper(theta=theta)
        runs[theta, 'heavy'] = run_estimation(cfg, HEAVY, HANGING, pd_on_estimate, DT, 5000)
        runs[theta, 'nominal'] = run_estimation(cfg, NOMINAL, HANGING, pd_on_estimate, DT, 5000)
    r0 = report('theta = 0, +30 % inertia', runs[0.0, 'heavy'])[1]
    r1 = report(f'theta = {theta_big:g}, +30 % inertia', runs[theta_big, 'heavy'])[1]
    print(f'mismatch rate RMSE ratio theta={theta_big:g} / theta=0: {r1 / r0:.3f}')
    # with the nominal plant both are exact, so the difference is robustness, not accuracy
    assert rmse(runs[0.0, 'nominal'], 1.0) < 1e-9
    assert rmse(runs[theta_big, 'nominal'], 1.0) < 1e-9
    assert r1 <= 0.85 * r0, f'theta={theta_big:g} should cut the mismatch error >= 15 %'
    # no existence failure outside the start-up transient
    assert np.all(runs[theta_big, 'heavy'].health[100:] == FilterHealth.OK)


@pytest.mark.slow
def test_theta_versus_q_inflation_tradeoff():
    """Not an assertion of benefit: noise cost and mismatch error of theta vs a larger Q.

    Measured finding (docs/estimator.md): theta buys mismatch robustness at a noise cost, and a
    Kalman filter (theta = 0) with a larger rate intensity q buys the same or more at a lower
    cost, i.e. on this plant theta does not beat re-tuning Q.
    """
    print()
    for q, theta in ((1.0, 0.0), (1.0, 10.0), (1.0, 20.0), (3.0, 0.0)):
        cfg = FilterConfig.paper(theta=theta, Q=(1e-8, q) * 3)
        noisy = run_estimation(cfg, NOMINAL, offset_start(), U_EQ, DT, 3000, noise_std=1e-3,
                               seed=42)
        heavy = run_estimation(cfg, HEAVY, HANGING, pd_on_estimate, DT, 5000)
        noise_rmse, mismatch_rmse = rmse(noisy, 1.0), rmse(heavy, 1.0)
        print(f'q = {q:g} rad^2/s^3, theta = {theta:g}: rate RMSE with sigma = 1e-3 rad '
              f'{noise_rmse:.3e}, with +30 % inertia {mismatch_rmse:.3e} rad/s')
        assert noise_rmse < 0.15 and mismatch_rmse < 5e-3


def test_printed_linear_propagation_is_much_worse():
    """Ablation of deviation 1: propagate x^-(k+1) = Phi x + Gamma u (eq. 75 read literally,
    the linearization without its affine offset) instead of RK4 of the nonlinear model."""
    from brachiation_estimator import discretize_jacobian, hinf_predict, hinf_update
    from brachiation_model import linearize, rk4_step
    cfg = FilterConfig(theta=0.0)
    x_true = offset_start()
    x_lin = np.zeros(6)
    x_lin[list(ANGLE_INDICES)] = x_true[list(ANGLE_INDICES)]
    x_nl = x_lin.copy()
    P_lin = P_nl = cfg.P0
    err_lin, err_nl = [], []
    for k in range(2000):
        y = x_true[list(ANGLE_INDICES)]
        x_lin, P_lin, _ = hinf_update(x_lin, P_lin, y, cfg.R, cfg.W, 0.0)
        x_nl, P_nl, _ = hinf_update(x_nl, P_nl, y, cfg.R, cfg.W, 0.0)
        if k >= 1000:
            err_lin.append(x_lin - x_true)
            err_nl.append(x_nl - x_true)
        A, B = linearize(x_lin, U_EQ, NOMINAL)
        _, P_lin = hinf_predict(x_lin, P_lin, U_EQ, DT, NOMINAL, cfg.Q)
        x_lin = discretize_jacobian(A, DT) @ x_lin + (B * DT) @ U_EQ
        x_nl, P_nl = hinf_predict(x_nl, P_nl, U_EQ, DT, NOMINAL, cfg.Q)
        x_true = rk4_step(x_true, U_EQ, DT, NOMINAL, substeps=4)
    rate = list(RATE_INDICES)
    rmse_lin = float(np.sqrt(np.mean(np.square(err_lin)[:, rate])))
    rmse_nl = float(np.sqrt(np.mean(np.square(err_nl)[:, rate])))
    print(f'\nrate RMSE after 1 s: printed linear propagation {rmse_lin:.3e} rad/s, '
          f'nonlinear RK4 {rmse_nl:.3e} rad/s')
    assert rmse_lin > 1e6 * rmse_nl and rmse_lin > 1e-2


def test_estimation_run_is_the_offline_loop_with_the_simulators_dropout():
    """run_estimation drives the offline loop (the one plant loop): a measurement dropout is the
    simulator's fault (no sample: the estimator predicts through it, as the node does), and the
    filter is the loop's own estimator's."""
    import brachiation_experiments.estimation_study as study
    from brachiation_estimator.hinf_recursion import FilterHealth as Health

    assert not hasattr(study, 'Simulator') and not hasattr(study, 'StateEstimator'), \
        'the study builds no plant or estimator of its own'
    run = run_estimation(FilterConfig(), NOMINAL, offset_start(), U_EQ, DT, 1000,
                         dropout=(0.3, 0.05))
    gap = (run.t >= 0.3 - 1e-9) & (run.t < 0.35 - 1e-9)
    assert gap.sum() == 50 and np.isnan(run.y[gap]).all() and not np.isnan(run.y[~gap]).any()
    assert np.all(run.health[gap] == Health.NO_MEASUREMENT)
    assert np.all(run.health[~gap] == Health.OK)
    assert rmse(run, 0.5) < 1e-3, 'the estimate recovers after the dropout'
