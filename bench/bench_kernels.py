#!/usr/bin/env python3
"""The compiled kernels against the numpy path, side by side in one run (issue 20, item 3).

Usage: ``.venv/bin/python bench/bench_kernels.py [--quick] [--passes N] [--results FILE]``

Three comparisons, each backend switched with :func:`brachiation_model.kernels.use` in the same
process, the passes interleaved (numpy, numba, numpy, ...) so that a load change on the shared
machine hits both alike:

- ``offline tick``: the whole offline loop (:func:`run_offline`: plant RK4, estimator, controller
  and their loop policies) on the paper's setpoint schedule 4 (40 s, 1 kHz; ``--quick``: 5 s),
  wall time per tick, best pass; the two runs' states, torques and estimates must agree to 1e-9;
- ``controller tick``: :meth:`HInfinityController.compute` along the recorded estimates of that
  run on each backend, against ``scipy.linalg.solve_continuous_are`` (linearization + CARE +
  gain) on every 10th state (bench_riccati's rows);
- ``estimator step``: :meth:`StateEstimator.advance` and the filter class on each backend against
  the textbook filter (explicit inverses, eigvalsh, expm; bench_filter's rows), mean per sample.

Controller rows: the median tick of the best pass. Figures go to ``--results`` (default: none; the lead
merges them into ``bench/results.json`` on the idle machine) under ``kernels_*`` keys.
"""
import argparse
import datetime
import json
import os
import sys
import time

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import numpy as np  # noqa: E402

from brachiation_experiments.offline_loop import run_offline  # noqa: E402
from brachiation_experiments.scenario import validate_scenario  # noqa: E402
from brachiation_model import equilibrium_torque, kernels, paper  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_filter  # noqa: E402
import bench_riccati  # noqa: E402
from results_io import merge_results  # noqa: E402

BACKENDS = ('numpy', 'numba')
SCHEDULE = 4


def paper_run(duration: float):
    schedule = paper.paper_schedule(SCHEDULE, duration=duration)
    th0 = np.asarray(schedule[0].theta) + 0.1
    return validate_scenario({
        'name': f'bench_kernels_{SCHEDULE}', 'duration': duration,
        'initial_state': [th0[0], 0.0, th0[1], 0.0, th0[2], 0.0],
        'setpoints': [{'t': s.t, 'theta': list(s.theta)} for s in schedule]})


def offline_ticks(scenario, passes: int) -> dict:
    """Best-pass wall time per tick [us] of each backend, and the runs' largest difference."""
    best, runs = {b: np.inf for b in BACKENDS}, {}
    for name in BACKENDS:                       # compile / load the kernels outside the timing
        with kernels.use(name):
            run_offline(paper_run(0.01))
    for _ in range(passes):
        for name in BACKENDS:
            with kernels.use(name):
                t0 = time.perf_counter()
                runs[name] = run_offline(scenario).run
                wall = time.perf_counter() - t0
            best[name] = min(best[name], 1e6 * wall / len(runs[name].t))
    a, b = runs['numpy'], runs['numba']
    diff = max(float(np.abs(getattr(a, f) - getattr(b, f)).max()) for f in ('x', 'u', 'x_est'))
    if not diff <= 1e-9:
        raise AssertionError(f'numba and numpy runs differ by {diff:.2e} (> 1e-9)')
    return {'us': best, 'max_diff': diff, 'ticks': len(a.t)}


def controller_rows(duration: float, passes: int) -> dict:
    states, segments, schedule, cfg = bench_riccati.recorded_run(duration)
    u_eq = [equilibrium_torque(th, cfg.model) for th in schedule]
    strided = [(x, u_eq[s]) for x, s in zip(states, segments)][::10]
    rows = {}
    for _ in range(passes):
        for name in BACKENDS:
            with kernels.use(name):
                times, _ = bench_riccati.run_controller(states, segments, schedule, cfg)
            rows.setdefault(name, []).append(float(np.median(times)))
        times, _ = bench_riccati.run_scipy_care(strided, cfg)
        rows.setdefault('scipy care', []).append(float(np.median(times)))
    return {name: min(v) for name, v in rows.items()}


def estimator_rows(passes: int) -> dict:
    """Mean time per sample [us] of the estimator, the filter class and the textbook filter over
    bench_filter's recorded run (best pass)."""
    params, cfg = bench_filter.RobotParams(), bench_filter.FilterConfig()
    with kernels.use('numpy'):
        ys, us, _ = bench_filter.record_run(params, cfg)
    variants = [(f'{what} {name}', name, fn) for name in BACKENDS for what, fn in
                (('estimator step', bench_filter.estimator_run),
                 ('filter step', bench_filter.class_run))]
    variants.append(('textbook', 'numpy', bench_filter.baseline_run))
    best = {}
    for _ in range(passes):
        for label, name, fn in variants:
            with kernels.use(name):
                fn(cfg, ys[:10], us[:10])        # the objects' first calls outside the timing
                t0 = time.perf_counter()
                fn(cfg, ys, us)
                wall = time.perf_counter() - t0
            best[label] = min(best.get(label, np.inf), 1e6 * wall / bench_filter.N_SAMPLES)
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='5 s of the schedule, 2 passes')
    parser.add_argument('--passes', type=int, default=None, help='passes (default 3)')
    parser.add_argument('--results', default=None, help='merge the figures into this JSON file')
    args = parser.parse_args(argv)
    duration = 5.0 if args.quick else 40.0
    passes = args.passes or (2 if args.quick else 3)
    t_start = time.perf_counter()
    load = [os.getloadavg()[0]]
    offline = offline_ticks(paper_run(duration), passes)
    ctrl = controller_rows(min(duration, 10.0), passes)
    est = estimator_rows(passes)
    load.append(os.getloadavg()[0])
    us = offline['us']
    print(f'offline tick, paper schedule {SCHEDULE}, {offline["ticks"]} ticks, best of {passes}: '
          f'numpy {us["numpy"]:.1f} us, numba {us["numba"]:.1f} us -> '
          f'{us["numpy"] / us["numba"]:.2f}x; runs differ by {offline["max_diff"]:.1e}')
    care = ctrl['scipy care']
    for name in BACKENDS:
        print(f'controller tick {name}: {ctrl[name]:.1f} us (p50), scipy care {care:.1f} us -> '
              f'{care / ctrl[name]:.1f}x')
    for name in BACKENDS:
        step, flt = est[f'estimator step {name}'], est[f'filter step {name}']
        print(f'estimator step {name}: {step:.1f} us, filter step {flt:.1f} us; textbook '
              f'{est["textbook"]:.1f} us -> {est["textbook"] / step:.2f}x / '
              f'{est["textbook"] / flt:.2f}x')
    print(f'load {load[0]:.2f} -> {load[1]:.2f}; bench wall {time.perf_counter() - t_start:.0f} s')
    figures = {
        'kernels_offline_tick_us_numpy': round(us['numpy'], 1),
        'kernels_offline_tick_us_numba': round(us['numba'], 1),
        'kernels_offline_tick_speedup': round(us['numpy'] / us['numba'], 2),
        'kernels_offline_max_diff': float(f'{offline["max_diff"]:.2e}'),
        'kernels_controller_tick_us_p50': {b: round(ctrl[b], 1) for b in BACKENDS},
        'kernels_scipy_care_us_p50': round(care, 1),
        'kernels_controller_tick_vs_scipy_care': {b: round(care / ctrl[b], 1) for b in BACKENDS},
        'kernels_estimator_step_us_mean': {b: round(est[f'estimator step {b}'], 1)
                                          for b in BACKENDS},
        'kernels_filter_step_us_mean': {b: round(est[f'filter step {b}'], 1) for b in BACKENDS},
        'kernels_textbook_filter_us': round(est['textbook'], 1),
        'kernels_estimator_step_vs_textbook': {
            b: round(est['textbook'] / est[f'estimator step {b}'], 2) for b in BACKENDS},
        'kernels_bench': {
            'date': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
            'load_average_1min': load, 'passes': passes, 'simulated_s': duration},
    }
    if args.results:
        merge_results(figures, args.results)
        print(f'wrote {args.results}')
    else:
        print(json.dumps(figures, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
