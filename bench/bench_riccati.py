#!/usr/bin/env python3
"""Benchmark one H-infinity controller tick (linearize + Riccati + gain) against SciPy, same run.

Usage: ``.venv/bin/python bench/bench_riccati.py [--quick]``

The states are a realistic sequence: consecutive 1 kHz ticks of a closed-loop run of the default
controller (true state, RK4 plant) on the paper's setpoint schedule 8 (a = 3 -> 5 step), so the
warm start sees what it sees in operation, including the setpoint step.

Rows (every row includes ``brachiation_model.linearize`` and ``K = B^T P / r``):

- ``ours fast``: :class:`HInfRiccatiSolver` as the controller runs it -- Newton-Kleinman
  warm-started from the previous tick, 21x21 Kronecker Lyapunov solves, Schur fallback, full
  verification (eigenvalues of P, residual, two 6x6 eigenvalue problems);
- ``ours schur``: the same solver with ``warm_start=False`` (ordered Schur + Newton polish +
  verification every tick);
- ``nk scipy-lyap``: the same Newton-Kleinman iteration but each Lyapunov solve done by
  ``scipy.linalg.solve_continuous_lyapunov`` (no verification) -- what the Kronecker solve buys;
- ``scipy care``: ``scipy.linalg.solve_continuous_are(A, [B, I], Q, diag(r/2 I, -rho^2 I))``, the
  baseline (no verification).

Per-tick times are measured with ``perf_counter_ns`` over the whole sequence, several passes; the
median and 95th percentile over all ticks of the best pass are printed, with ratios on the median.
"""

import argparse
import sys
import time

import numpy as np
import scipy
import scipy.linalg as sla

from brachiation_control.controller_config import ControllerConfig
from brachiation_control.hinf_are import solve_hinf_are_schur
from brachiation_control.hinf_controller import HInfinityController
from brachiation_control.riccati_solver import HInfRiccatiSolver
from brachiation_experiments.offline_loop import run_offline
from brachiation_experiments.scenario import validate_scenario
from brachiation_model import equilibrium_torque, linearize, paper


def closed_loop_sequence(duration):
    """(x_hat, u*) of consecutive ticks of a closed-loop run of paper schedule 8 (a step at
    T/2), through the offline loop (the nodes' cores), with the setpoint-torque linearization."""
    cfg = ControllerConfig()
    schedule = paper.paper_schedule(8, duration=duration)
    th0 = np.asarray(schedule[0].theta) + 0.1
    scenario = validate_scenario({
        'name': 'bench_schedule_8', 'duration': duration,
        'initial_state': [th0[0], 0.0, th0[1], 0.0, th0[2], 0.0],
        'setpoints': [{'t': s.t, 'theta': list(s.theta)} for s in schedule]})
    run = run_offline(scenario).run
    u_eq = [equilibrium_torque(s.theta, cfg.model) for s in schedule]
    active = [paper.active_setpoint(schedule, t) for t in run.t_est]
    return [(x, u_eq[k]) for x, k in zip(run.x_est, active)], cfg


def run_ours(seq, cfg, warm):
    solver = HInfRiccatiSolver(cfg.Q, cfg.r, cfg.rho, nk_max_iter=cfg.nk_max_iter, warm_start=warm)
    p, inv_r = cfg.model, 1.0 / cfg.r
    times, gains = [], []
    for x, u in seq:
        t0 = time.perf_counter_ns()
        A, B = linearize(x, u, p)
        res = solver.solve(A, B)
        K = (B.T @ res.P) * inv_r
        times.append(time.perf_counter_ns() - t0)
        gains.append(K)
    return times, gains


def run_nk_scipy_lyap(seq, cfg, tol=1e-10, max_iter=6):
    p, inv_r, Q, LLt = cfg.model, 1.0 / cfg.r, cfg.Q, np.eye(6) / cfg.rho ** 2
    P = None
    times, gains = [], []
    for x, u in seq:
        t0 = time.perf_counter_ns()
        A, B = linearize(x, u, p)
        S = (2.0 * inv_r) * (B @ B.T) - LLt
        if P is None:
            P = solve_hinf_are_schur(A, B, Q, cfg.r, cfg.rho)
        for _ in range(max_iter):
            R = A.T @ P + P @ A + Q - P @ S @ P
            if np.linalg.norm(R) <= tol * (2 * np.linalg.norm(A.T @ P) + np.linalg.norm(Q)
                                           + np.linalg.norm(P @ S @ P)):
                break
            P = sla.solve_continuous_lyapunov((A - S @ P).T, -(Q + P @ S @ P))
            P = 0.5 * (P + P.T)
        K = (B.T @ P) * inv_r
        times.append(time.perf_counter_ns() - t0)
        gains.append(K)
    return times, gains


def run_scipy_care(seq, cfg):
    p, inv_r, Q = cfg.model, 1.0 / cfg.r, cfg.Q
    Ra = np.diag([cfg.r / 2.0] * 2 + [-cfg.rho ** 2] * 6)
    eye = np.eye(6)
    times, gains = [], []
    for x, u in seq:
        t0 = time.perf_counter_ns()
        A, B = linearize(x, u, p)
        P = sla.solve_continuous_are(A, np.hstack([B, eye]), Q, Ra)
        K = (B.T @ P) * inv_r
        times.append(time.perf_counter_ns() - t0)
        gains.append(K)
    return times, gains


def best_pass(fn, passes):
    """Run ``fn`` ``passes`` times; keep the pass with the lowest median tick time."""
    best = None
    for _ in range(passes):
        times, gains = fn()
        us = np.asarray(times) * 1e-3
        if best is None or np.median(us) < np.median(best[0]):
            best = (us, gains)
    return best


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='shorter sequence, fewer passes')
    args = parser.parse_args(argv)
    duration, passes = (1.0, 2) if args.quick else (4.0, 3)
    t_start = time.perf_counter()
    seq, cfg = closed_loop_sequence(duration)
    rows = [
        ('ours fast', lambda: run_ours(seq, cfg, True)),
        ('ours schur', lambda: run_ours(seq, cfg, False)),
        ('nk scipy-lyap', lambda: run_nk_scipy_lyap(seq, cfg)),
        ('scipy care', lambda: run_scipy_care(seq, cfg)),
    ]
    results = {name: best_pass(fn, passes) for name, fn in rows}

    # The implementations must agree before their speed means anything.
    ref = results['scipy care'][1]
    for name, (_, gains) in results.items():
        err = max(np.max(np.abs(k - kr)) / np.max(np.abs(kr)) for k, kr in zip(gains, ref))
        assert err < 1e-7, f'{name}: gain differs from scipy by {err:.2e} (relative)'

    base = float(np.median(results['scipy care'][0]))
    fast = float(np.median(results['ours fast'][0]))
    print(f'python {sys.version.split()[0]}, numpy {np.__version__}, scipy {scipy.__version__}; '
          f'{len(seq)} consecutive 1 kHz ticks of paper schedule 8, best of {passes} passes')
    print(f'Q = diag{cfg.q_diag}, r = {cfg.r:g}, rho = {cfg.rho:g}; times in us per tick '
          f'(linearize + Riccati + gain)')
    print(f'{"method":<14} {"median":>9} {"p95":>9} {"max":>9} {"care/this":>10} {"this/fast":>10}')
    for name, (us, _) in results.items():
        med = float(np.median(us))
        print(f'{name:<14} {med:9.1f} {np.percentile(us, 95):9.1f} {us.max():9.1f} '
              f'{base / med:9.1f}x {med / fast:9.2f}x')
    print(f'gains agree with scipy care to < 1e-7 relative on every tick; '
          f'bench wall time {time.perf_counter() - t_start:.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
