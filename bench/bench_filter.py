#!/usr/bin/env python3
"""Benchmark of one H-infinity filter step (update + predict) against a textbook baseline.

Run: ``.venv/bin/python bench/bench_filter.py`` (about 5-10 s; one BLAS thread unless
``OPENBLAS_NUM_THREADS`` is set). All variants process the same
recorded run (PD on the estimate from hanging down to setpoint 1, 1 kHz, sigma = 1e-3 rad angle
noise) in the same process; times are the best of several repetitions, in microseconds per
sample. Also measured: the error and cost of the Phi approximation and of Q_d.

Per-step distributions (``make bench`` merges them into ``bench/results.json``):
``estimator_step_us_p50/p99`` is one :meth:`StateEstimator.advance` call (what estimator_node
does per measurement: validation, policy, innovation gate, prediction and update);
``filter_step_us_p50/p99`` one ``update`` + ``predict`` of the filter class; ``reference`` is the
recursion as it was before the fast path (the pure functions :func:`hinf_update` +
:func:`hinf_predict`, which the class used to call), ``baseline`` the textbook form below.

Baseline = the same recursion (same theta, margin and Q_d) written the obvious way: eq. 74 with
explicit ``np.linalg.inv`` (R^-1, D, and P^-1 for the existence check, tested with ``eigvalsh``)
and ``scipy.linalg.expm`` for Phi. It must agree with our ``phi_method='expm'`` variant.
"""

import math
import os
import sys
import time
from pathlib import Path

# 6x6 problems never gain from BLAS threads, and on a loaded machine idle OpenBLAS workers spin:
# scipy.linalg.expm then varied between 13 and 670 us per call (our default path stayed ~67 us
# per step). Pin one thread unless the caller chose otherwise (export OPENBLAS_NUM_THREADS=2 to
# see the effect). Must happen before numpy is imported.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402

from brachiation_model import RobotParams, equilibrium_torque, linearize, rk4_step  # noqa: E402
from brachiation_estimator import (  # noqa: E402
    EstimatorConfig, FilterConfig, HInfinityKalmanFilter, StateEstimator, discretize_jacobian,
    discretize_process_noise, hinf_predict, hinf_update, measurement_matrix)
from brachiation_estimator.hinf_recursion import van_loan_discretization as van_loan  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results_io import merge_results  # noqa: E402

DT = 1e-3            # s
N_SAMPLES = 2000     # 2 s of data
REPEATS = 7
SP = np.array([math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5])


def record_run(params, cfg):
    """Plant + filter in closed loop; returns the measurements and inputs it produced."""
    rng = np.random.default_rng(0)
    u_eq = equilibrium_torque(SP, params)
    filt = HInfinityKalmanFilter(cfg)
    x = np.array([math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0])
    filt.reset(x)
    ys, us, xs = [], [], []
    for _ in range(N_SAMPLES):
        y = x[[0, 2, 4]] + 1e-3 * rng.standard_normal(3)
        filt.update(y)
        u = u_eq + 40.0 * (SP[:2] - filt.x[[0, 2]]) - 10.0 * filt.x[[1, 3]]
        filt.predict(u, DT)
        ys.append(y)
        us.append(u)
        xs.append(x)
        x = rk4_step(x, u, DT, params, substeps=4)
    return ys, us, np.array(xs)


def baseline_run(cfg, ys, us, out=None):
    """Textbook implementation of eqs. 74-75 (nonlinear propagation like ours)."""
    params = cfg.params
    C = measurement_matrix(cfg.measured_indices)
    I6 = np.eye(6)
    x, P = start_state(cfg, ys[0]), cfg.P0.copy()
    Q, R, W, theta = cfg.Q, cfg.R, cfg.W, cfg.theta
    theta_check = theta / (1.0 - cfg.existence_margin)
    for k, (y, u) in enumerate(zip(ys, us)):
        R_inv = np.linalg.inv(R)
        M = np.linalg.inv(P) - theta_check * W + C.T @ R_inv @ C
        th = theta if np.linalg.eigvalsh(M).min() > 0.0 else 0.0
        D = np.linalg.inv(I6 - th * W @ P + C.T @ R_inv @ C @ P)
        K = P @ D @ C.T @ R_inv
        x = x + K @ (y - C @ x)
        P = P @ D
        if out is not None:
            out[k] = x
        A, _ = linearize(x, u, params)
        Phi = scipy.linalg.expm(A * DT)
        x = rk4_step(x, u, DT, params)
        Mq = I6 + 0.5 * DT * A
        P = Phi @ P @ Phi.T + DT * (Mq @ Q @ Mq.T)
    return x


def start_state(cfg, y0):
    """The first measured angles with zero rates."""
    x0 = cfg.x0.copy()
    x0[[0, 2, 4]] = y0
    x0[[1, 3, 5]] = 0.0
    return x0


def class_run(cfg, ys, us, out=None, clock=None):
    """The filter class; ``out`` gets the posteriors, or with ``clock`` each step's time [ns]."""
    filt = HInfinityKalmanFilter(cfg)
    filt.reset(start_state(cfg, ys[0]))
    update, predict = filt.update, filt.predict
    for k, (y, u) in enumerate(zip(ys, us)):
        t0 = clock() if clock else 0
        update(y)
        if out is not None and not clock:
            out[k] = filt.x
        predict(u, DT)
        if clock:
            out[k] = clock() - t0
    return filt


def functions_run(cfg, ys, us, out=None, clock=None):
    """The pure functions (the reference); ``out`` as in :func:`class_run`."""
    x = start_state(cfg, ys[0])
    P = cfg.P0
    for k, (y, u) in enumerate(zip(ys, us)):
        t0 = clock() if clock else 0
        x, P, _ = hinf_update(x, P, y, cfg.R, cfg.W, cfg.theta,
                              existence_margin=cfg.existence_margin)
        if out is not None and not clock:
            out[k] = x
        x, P = hinf_predict(x, P, u, DT, cfg.params, cfg.Q, phi_method=cfg.phi_method)
        if clock:
            out[k] = clock() - t0
    return x


def estimator_run(cfg, ys, us, out=None, clock=None):
    """The node's path: one :meth:`StateEstimator.advance` per measurement, stamps k * DT, with
    the filter ``cfg`` (None: the default)."""
    config = EstimatorConfig(rate=1.0 / DT) if cfg is None else EstimatorConfig(filter=cfg,
                                                                            rate=1.0 / DT)
    estimator = StateEstimator(config)
    advance = estimator.advance
    for k, (y, u) in enumerate(zip(ys, us)):
        # the node holds the last command: u of sample k is applied until sample k + 1
        t0 = clock() if clock else 0
        step = advance(k * DT, y, us[k - 1] if k else us[0])
        if clock:
            out[k] = clock() - t0
        elif out is not None:
            out[k] = step.x
    return estimator


def step_distributions(cfg, ys, us, only_estimators=False):
    """p50 / p99 per step [us] of each timed variant, repeats interleaved, all samples pooled.

    ``estimator_step`` is the default estimator, ``estimator_step_mismatch`` the same policy
    around ``FilterConfig.mismatch()`` (12 states); the filter steps are ``cfg``'s."""
    clock = time.perf_counter_ns
    variants = {'estimator_step': lambda out: estimator_run(None, ys, us, out, clock),
                'estimator_step_mismatch': lambda out: estimator_run(FilterConfig.mismatch(), ys,
                                                                     us, out, clock),
                'filter_step': lambda out: class_run(cfg, ys, us, out, clock),
                'reference_step': lambda out: functions_run(cfg, ys, us, out, clock)}
    if only_estimators:
        del variants['filter_step'], variants['reference_step']
    samples = {name: [] for name in variants}
    for _ in range(REPEATS):
        for name, run in variants.items():
            out = np.empty(N_SAMPLES)
            run(out)
            samples[name].append(out[1:])            # sample 0 starts the filter
    return {name: (1e-3 * np.percentile(np.concatenate(s), 50),
                   1e-3 * np.percentile(np.concatenate(s), 99)) for name, s in samples.items()}


def interleaved_best_us(variants, ys, us):
    """Best-of-REPEATS time per sample [us] of each ``(name, run_fn, cfg)``.

    The variants take turns within each repetition, so a load change on a shared machine hits
    all of them alike and the ratios stay meaningful.
    """
    best = {name: math.inf for name, _, _ in variants}
    for _ in range(REPEATS):
        for name, fn, cfg in variants:
            t0 = time.perf_counter()
            fn(cfg, ys, us)
            best[name] = min(best[name], time.perf_counter() - t0)
    return [(name, 1e6 * best[name] / N_SAMPLES) for name, _, _ in variants]


def time_call(fn, n=5000):
    best = math.inf
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, time.perf_counter() - t0)
    return 1e6 * best / n




def estimators_main():
    """``bench_filter.py estimators``: the mismatch filter's estimator step against the
    default's in the same run (ratio of the p50), nothing merged into results.json."""
    cfg = FilterConfig()
    ys, us, _ = record_run(RobotParams(), cfg)
    dist = step_distributions(cfg, ys, us, only_estimators=True)
    for name, (p50, p99) in dist.items():
        print(f'{name:24s} p50 {p50:7.1f} us  p99 {p99:7.1f} us')
    print(f'mismatch / default (p50): '
          f'{dist["estimator_step_mismatch"][0] / dist["estimator_step"][0]:.2f}')


def main():
    if sys.argv[1:] == ['estimators']:
        return estimators_main()
    t_start = time.perf_counter()
    params = RobotParams()
    cfg = FilterConfig()
    cfg_expm = cfg.replace(phi_method='expm')
    ys, us, xs = record_run(params, cfg)
    print(f'python {sys.version.split()[0]}, numpy {np.__version__}, scipy {scipy.__version__}, '
          f'OPENBLAS_NUM_THREADS={os.environ.get("OPENBLAS_NUM_THREADS", "unset")}')
    print(f'{N_SAMPLES} samples, best of {REPEATS}; default config '
          f'(theta={cfg.theta:g}, phi={cfg.phi_method})\n')

    # ---------------------------------------------------------------- step cost
    rows = interleaved_best_us([
        ('ours: HInfinityKalmanFilter (taylor2)', class_run, cfg),
        ('ours: HInfinityKalmanFilter (expm)', class_run, cfg_expm),
        ('ours: hinf_update + hinf_predict', functions_run, cfg),
        ('baseline: textbook inv + eigvalsh + expm', baseline_run, cfg),
    ], ys, us)
    base = rows[-1][1]
    print(f'{"variant":44s} {"us/step":>9s} {"baseline/this":>14s}')
    for name, us_step in rows:
        print(f'{name:44s} {us_step:9.1f} {base / us_step:14.2f}')

    dist = step_distributions(cfg, ys, us)
    print(f'\nper-step distribution over {REPEATS} x {N_SAMPLES - 1} steps:')
    print(f'{"":44s} {"p50 us":>9s} {"p99 us":>9s}')
    for name, (p50, p99) in dist.items():
        print(f'{name:44s} {p50:9.1f} {p99:9.1f}')
    ref50 = dist['reference_step'][0]
    print(f'  filter step: {ref50 / dist["filter_step"][0]:.2f}x faster than the reference '
          f'(p50), {base / rows[0][1]:.2f}x the textbook baseline (best mean)')

    x0 = xs[N_SAMPLES // 2]
    u0 = us[N_SAMPLES // 2]
    A0, _ = linearize(x0, u0, params)
    print('\ncomponents:')
    t_rk4 = time_call(lambda: rk4_step(x0, u0, DT, params))
    t_lin = time_call(lambda: linearize(x0, u0, params))
    print(f'  rk4_step (model)            {t_rk4:7.1f} us')
    print(f'  linearize (model)           {t_lin:7.1f} us')
    t_taylor = time_call(lambda: discretize_jacobian(A0, DT, 'taylor2'))
    t_expm = time_call(lambda: scipy.linalg.expm(A0 * DT), n=1000)
    print(f'  Phi taylor2                 {t_taylor:7.1f} us')
    print(f'  Phi scipy.linalg.expm       {t_expm:7.1f} us  ({t_expm / t_taylor:.0f}x taylor2)')

    # ---------------------------------------------------------------- accuracy of approximations
    Q = cfg.Q
    phi_err, qd_err = [], []
    for x, u in zip(xs[::10], us[::10]):
        A, _ = linearize(x, u, params)
        Phi_ex, Qd_ex = van_loan(A, Q, DT)
        Phi = discretize_jacobian(A, DT, 'taylor2')
        phi_err.append(np.linalg.norm(Phi - Phi_ex) / np.linalg.norm(Phi_ex))
        Qd = discretize_process_noise(A, Q, DT)
        qd_err.append(np.linalg.norm(Qd - Qd_ex) / np.linalg.norm(Qd_ex))
    phi_err, qd_err = np.array(phi_err), np.array(qd_err)
    print('\naccuracy along the run (relative Frobenius error vs Van Loan / expm):')
    print(f'  Phi taylor2: median {np.median(phi_err):.1e}, max {phi_err.max():.1e}')
    print(f'  Q_d midpoint: median {np.median(qd_err):.1e}, max {qd_err.max():.1e}')
    est_t = np.empty((N_SAMPLES, 6))
    est_e = np.empty((N_SAMPLES, 6))
    est_b = np.empty((N_SAMPLES, 6))
    est_f = np.empty((N_SAMPLES, 6))
    class_run(cfg, ys, us, est_t)
    class_run(cfg_expm, ys, us, est_e)
    baseline_run(cfg, ys, us, est_b)
    functions_run(cfg, ys, us, est_f)
    rate = [1, 3, 5]
    d_phi = np.abs(est_t - est_e).max(axis=1)
    print(f'  estimate difference taylor2 vs expm: max {d_phi.max():.1e} at sample '
          f'{int(np.argmax(d_phi))}, max after 50 ms {d_phi[50:].max():.1e}, '
          f'median {np.median(d_phi):.1e} (rad, rad/s)')
    print(f'  estimate difference ours (expm) vs baseline: max {np.abs(est_e - est_b).max():.1e}')
    print(f'  estimate difference class vs functions: max {np.abs(est_t - est_f).max():.1e}')
    rel = np.abs(est_t - est_f).max(axis=1) / np.abs(est_f).max(axis=1)
    print(f'  relative difference class vs functions (max-norm per sample): max {rel.max():.1e}')
    err = est_t - xs
    print(f'  rate RMSE (sigma = 1e-3 rad, after 1 s): '
          f'{np.sqrt(np.mean(err[N_SAMPLES // 2:, rate] ** 2)):.3e} rad/s')
    merge_results({
        'estimator_step_us_p50': round(dist['estimator_step'][0], 2),
        'estimator_step_us_p99': round(dist['estimator_step'][1], 2),
        'estimator_step_mismatch_us_p50': round(dist['estimator_step_mismatch'][0], 2),
        'estimator_step_mismatch_vs_default': round(dist['estimator_step_mismatch'][0]
                                                    / dist['estimator_step'][0], 2),
        'filter_step_us_p50': round(dist['filter_step'][0], 2),
        'filter_step_us_p99': round(dist['filter_step'][1], 2),
        'filter_reference_step_us_p50': round(ref50, 2),
        'filter_step_speedup_vs_reference': round(ref50 / dist['filter_step'][0], 2),
        'estimator_step_speedup_vs_reference': round(ref50 / dist['estimator_step'][0], 2),
        'filter_step_speedup_vs_textbook': round(base / rows[0][1], 2),
        'filter_vs_reference_max_rel_diff': float(f'{rel.max():.2e}'),
    })
    print(f'\nmerged into {Path(__file__).resolve().parent / "results.json"}')
    print(f'total bench time {time.perf_counter() - t_start:.1f} s')


if __name__ == '__main__':
    main()
