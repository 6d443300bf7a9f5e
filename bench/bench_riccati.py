#!/usr/bin/env python3
"""Benchmark the H-infinity controller tick and its Riccati solve against SciPy, same run.

Usage: ``.venv/bin/python bench/bench_riccati.py [--quick] [--passes N] [--no-json]``

The states are those of a real run: the offline loop (the nodes' cores: plant, H-infinity
filter, default controller, 1 kHz; equal to the DDS lockstep loop) on the paper's setpoint
schedule 4 (``a = 3 -> 3.8`` step at 20 s,
40 s, starting 0.1 rad off the first setpoint), recorded once and replayed, so the warm start
sees what it sees in operation, including the setpoint step.

Rows:

- ``controller tick``: :meth:`HInfinityController.compute` as the node calls it -- input check,
  linearization, Riccati solve (Newton-Kleinman warm start, Schur fallback, full verification),
  gain, error limit, integral action, clipping, the output record;
- ``riccati fast``: ``linearize`` + :meth:`HInfRiccatiSolver.solve` (its result carries the gain
  ``K = B^T P / r``) -- the Riccati part of the tick;
- ``riccati schur``: the same solver with ``warm_start=False`` (ordered Schur + Newton polish +
  verification every tick);
- ``nk scipy-lyap``: the same Newton-Kleinman iteration, each Lyapunov equation solved by
  ``scipy.linalg.solve_continuous_lyapunov`` (no verification);
- ``scipy care``: ``linearize`` + ``scipy.linalg.solve_continuous_are(A, [B, I], Q,
  diag(r/2 I, -rho^2 I))`` + gain, the baseline (no verification).

The baseline rows (schur, nk scipy-lyap, scipy care) run on every ``--stride``-th state of the
sequence (default 10).
Per-tick times are ``perf_counter_ns`` around each call, over several passes.  Two estimators
are printed: the per-tick minimum over the passes (what the code costs; a tick preempted in one
pass is clean in another -- the machine is shared) and the raw times of the best pass (lowest
median).  Ratios are medians against the ``scipy care`` row of the same invocation.  Accuracy is
checked, not assumed: every tick's accepted solution has a relative residual <= 1e-9, and the
gains agree with SciPy's to 1e-7 (relative) on the strided ticks.

Writes its figures into ``bench/results.json`` (read, update these keys, write back: other
benches own other keys).
"""

import argparse
import datetime
import os
import platform
import sys
import time

import numpy as np
import scipy
import scipy.linalg as sla

from brachiation_control.controller_config import ControllerConfig
from brachiation_control.hinf_are_solvers import solve_hinf_are_schur
from brachiation_control.hinf_controller import HInfinityController
from brachiation_control.riccati_solver import HInfRiccatiSolver
from brachiation_experiments.offline_loop import run_offline
from brachiation_experiments.scenario import validate_scenario
from brachiation_model import equilibrium_torque, linearize, paper

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from results_io import merge_results  # noqa: E402

RESULTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'results.json')
SCHEDULE = 4          # the paper's setpoint schedule with a step (a = 3 -> 3.8 at T/2)
MAX_RESIDUAL = 1e-9   # accuracy every accepted tick must reach


def recorded_run(duration):
    """The estimates the controller saw in a closed-loop run (the offline loop: the nodes' cores),
    ``(x_hat (N, 6), segment (N,), setpoint angles per segment, cfg)``."""
    cfg = ControllerConfig()
    schedule = paper.paper_schedule(SCHEDULE, duration=duration)
    th0 = np.asarray(schedule[0].theta) + 0.1
    run = run_offline(validate_scenario({
        'name': f'bench_schedule_{SCHEDULE}', 'duration': duration,
        'initial_state': [th0[0], 0.0, th0[1], 0.0, th0[2], 0.0],
        'setpoints': [{'t': s.t, 'theta': list(s.theta)} for s in schedule]})).run
    segments = np.array([paper.active_setpoint(schedule, t) for t in run.t_est])
    return run.x_est, segments, [s.theta for s in schedule], cfg


def run_controller(states, segments, schedule, cfg):
    """``HInfinityController.compute`` per tick, setpoints switched as in the recorded run."""
    ctrl = HInfinityController(cfg)
    perf = time.perf_counter_ns
    times = np.empty(len(states))
    worst_residual, segment = 0.0, -1
    for k, x in enumerate(states):
        if segments[k] != segment:
            segment = segments[k]
            ctrl.set_setpoint(schedule[segment])
        t0 = perf()
        out = ctrl.compute(x)
        times[k] = perf() - t0
        if not out.riccati_ok:
            raise AssertionError(f'tick {k}: Riccati failed ({out.message})')
        worst_residual = max(worst_residual, out.residual)
    if not worst_residual <= MAX_RESIDUAL:
        raise AssertionError(f'relative residual {worst_residual:.2e} > {MAX_RESIDUAL:g}')
    return times * 1e-3, None


def run_solver(seq, cfg, warm):
    solver = HInfRiccatiSolver(cfg.Q, cfg.r, cfg.rho, nk_max_iter=cfg.nk_max_iter,
                               warm_start=warm)
    p = cfg.model
    perf = time.perf_counter_ns
    times, gains = np.empty(len(seq)), []
    for k, (x, u) in enumerate(seq):
        t0 = perf()
        A, B = linearize(x, u, p)
        res = solver.solve(A, B)
        times[k] = perf() - t0
        if not (res.ok and res.residual <= MAX_RESIDUAL):
            raise AssertionError(f'tick {k}: {res.status.value}, residual {res.residual:.2e}')
        gains.append(res.K)
    return times * 1e-3, gains


def run_nk_scipy_lyap(seq, cfg, tol=1e-10, max_iter=6):
    p, inv_r, Q, LLt = cfg.model, 1.0 / cfg.r, cfg.Q, np.eye(6) / cfg.rho ** 2
    P = None
    perf = time.perf_counter_ns
    times, gains = np.empty(len(seq)), []
    for k, (x, u) in enumerate(seq):
        t0 = perf()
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
        times[k] = perf() - t0
        gains.append(K)
    return times * 1e-3, gains


def run_scipy_care(seq, cfg):
    p, inv_r, Q = cfg.model, 1.0 / cfg.r, cfg.Q
    Ra = np.diag([cfg.r / 2.0] * 2 + [-cfg.rho ** 2] * 6)
    eye = np.eye(6)
    perf = time.perf_counter_ns
    times, gains = np.empty(len(seq)), []
    for k, (x, u) in enumerate(seq):
        t0 = perf()
        A, B = linearize(x, u, p)
        P = sla.solve_continuous_are(A, np.hstack([B, eye]), Q, Ra)
        K = (B.T @ P) * inv_r
        times[k] = perf() - t0
        gains.append(K)
    return times * 1e-3, gains


def measure(fn, passes):
    """Per-tick minimum over ``passes`` runs, the best pass's raw times, and its gains."""
    runs = [fn() for _ in range(passes)]
    per_tick_min = np.min([times for times, _ in runs], axis=0)
    best_times, gains = min(runs, key=lambda run: np.median(run[0]))
    return per_tick_min, best_times, gains


def stats(us):
    return {'p50': float(np.median(us)), 'p99': float(np.percentile(us, 99)),
            'max': float(np.max(us))}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true',
                        help='10 s of the schedule instead of 40 s, 2 passes')
    parser.add_argument('--passes', type=int, default=None, help='passes per row (default 3)')
    parser.add_argument('--stride', type=int, default=10,
                        help='baseline rows run on every STRIDE-th state (default 10)')
    parser.add_argument('--no-json', action='store_true', help='do not write results.json')
    args = parser.parse_args(argv)
    duration = 10.0 if args.quick else 40.0
    passes = args.passes or (2 if args.quick else 3)
    t_start = time.perf_counter()

    states, segments, schedule, cfg = recorded_run(duration)
    u_eq = [equilibrium_torque(th, cfg.model) for th in schedule]
    seq = [(x, u_eq[s]) for x, s in zip(states, segments)]   # setpoint-torque linearization
    strided = seq[::args.stride]
    rows = [
        ('controller tick', len(seq), lambda: run_controller(states, segments, schedule, cfg)),
        ('riccati fast', len(seq), lambda: run_solver(seq, cfg, True)),
        ('riccati schur', len(strided), lambda: run_solver(strided, cfg, False)),
        ('nk scipy-lyap', len(strided), lambda: run_nk_scipy_lyap(strided, cfg)),
        ('scipy care', len(strided), lambda: run_scipy_care(strided, cfg)),
    ]
    results = {name: (n, measure(fn, passes)) for name, n, fn in rows}

    # The implementations must agree before their speed means anything.
    ref = results['scipy care'][1][2]
    for name in ('riccati fast', 'riccati schur', 'nk scipy-lyap'):
        gains = results[name][1][2]
        gains = gains[::args.stride] if len(gains) == len(seq) else gains
        err = max(np.max(np.abs(k - kr)) / np.max(np.abs(kr)) for k, kr in zip(gains, ref))
        assert err < 1e-7, f'{name}: gain differs from scipy by {err:.2e} (relative)'

    base = float(np.median(results['scipy care'][1][0]))
    print(f'python {sys.version.split()[0]}, numpy {np.__version__}, scipy {scipy.__version__}; '
          f'{len(seq)} ticks of paper schedule {SCHEDULE} ({duration:g} s at 1 kHz), '
          f'{passes} passes; baseline rows on every {args.stride}th tick')
    print(f'Q = diag{cfg.q_diag}, r = {cfg.r:g}, rho = {cfg.rho:g}; us per tick')
    print(f'{"":<16} {"ticks":>6} | {"per-tick min over passes":^26} | '
          f'{"best pass, raw":^18} | {"care/this":>9}')
    print(f'{"row":<16} {"":>6} | {"p50":>8} {"p99":>8} {"max":>8} | {"p50":>8} {"p99":>9} |')
    for name, (n, (tick_min, raw, _)) in results.items():
        m, r = stats(tick_min), stats(raw)
        print(f'{name:<16} {n:>6} | {m["p50"]:8.1f} {m["p99"]:8.1f} {m["max"]:8.0f} | '
              f'{r["p50"]:8.1f} {r["p99"]:9.1f} | {base / m["p50"]:8.1f}x')
    print(f'every accepted tick: relative residual <= {MAX_RESIDUAL:g}; gains agree with scipy '
          f'care to < 1e-7 relative; bench wall time {time.perf_counter() - t_start:.1f} s')

    tick_min, tick_best = results['controller tick'][1][:2]
    tick, tick_raw = stats(tick_min), stats(tick_best)
    ric_min, ric_best = results['riccati fast'][1][:2]
    ric, ric_raw = stats(ric_min), stats(ric_best)
    care = stats(results['scipy care'][1][0])
    schur = stats(results['riccati schur'][1][0])
    updates = {
        'controller_tick_us_p50': tick['p50'],
        'controller_tick_us_p99': tick['p99'],
        'controller_tick_us_p50_raw': tick_raw['p50'],
        'controller_tick_us_p99_raw': tick_raw['p99'],
        'riccati_tick_us_p50': ric['p50'],
        'riccati_tick_us_p99': ric['p99'],
        'riccati_tick_us_p50_raw': ric_raw['p50'],
        'riccati_tick_us_p99_raw': ric_raw['p99'],
        'riccati_schur_us_p50': schur['p50'],
        'scipy_care_us_p50': care['p50'],
        'scipy_care_us_p99': care['p99'],
        'riccati_speedup_vs_scipy': care['p50'] / ric['p50'],
        'controller_tick_vs_scipy_care': tick['p50'] / care['p50'],
        'riccati_bench': {
            'date': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
            'machine': f'{platform.machine()} {platform.processor() or ""}'.strip()
            + f', {os.cpu_count()} cpus, load {os.getloadavg()[0]:.1f}',
            'ticks': len(seq), 'passes': passes, 'stride': args.stride,
            'estimator': 'per-tick minimum over passes (*_raw: best pass)',
        },
    }
    if not args.no_json:
        merge_results(updates, RESULTS)
        print(f'wrote {len(updates)} keys to {os.path.relpath(RESULTS)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
