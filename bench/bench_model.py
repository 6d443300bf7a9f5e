#!/usr/bin/env python3
"""Benchmark the model's hot-path functions against a plain numpy baseline run beside them.

Usage: ``.venv/bin/python bench/bench_model.py [--quick]``

Ours: ``x_dot``, ``linearize`` (exact Jacobians), ``rk4_step`` from ``brachiation_model``
(plain-float math, structured 3x3 solve with M23 = 0, per-params constants cached).

Baseline, measured in the same run on the same states:
- x_dot: build M, C, G, F_v as numpy arrays (the package's public ``mass_matrix`` etc.) and
  ``np.linalg.solve`` the 3x3 system;
- linearize: central finite differences of that baseline x_dot (12 + 4 evaluations);
- rk4_step: classic RK4 written with numpy vector arithmetic over the baseline x_dot.

Each timing is ``timeit`` with several repeats cycling over a fixed set of random states; the best
and the median per-call times are printed, with the ratio baseline / ours on the median.
"""

import argparse
import statistics
import sys
import timeit

import numpy as np

import brachiation_model as bm


def baseline_x_dot(x, u, p):
    th = x[0::2]
    w = x[1::2]
    M = bm.mass_matrix(th, p)
    rhs = (np.array([u[0], u[1], 0.0]) - bm.coriolis(th, w, p) - bm.gravity(th, p)
           - bm.friction(w, p))
    out = np.empty(6)
    out[0::2] = w
    out[1::2] = np.linalg.solve(M, rhs)
    return out


_EYE6 = np.eye(6)
_EYE2 = np.eye(2)


def baseline_linearize(x, u, p, h=1e-6):
    A = np.empty((6, 6))
    B = np.empty((6, 2))
    for j in range(6):
        e = h * _EYE6[j]
        A[:, j] = (baseline_x_dot(x + e, u, p) - baseline_x_dot(x - e, u, p)) / (2 * h)
    for j in range(2):
        e = h * _EYE2[j]
        B[:, j] = (baseline_x_dot(x, u + e, p) - baseline_x_dot(x, u - e, p)) / (2 * h)
    return A, B


def baseline_rk4_step(x, u, dt, p):
    k1 = baseline_x_dot(x, u, p)
    k2 = baseline_x_dot(x + 0.5 * dt * k1, u, p)
    k3 = baseline_x_dot(x + 0.5 * dt * k2, u, p)
    k4 = baseline_x_dot(x + dt * k3, u, p)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _time(fn, cases, repeat, target_s):
    """Per-call times [us] of fn over the cases: (best, median)."""
    n_cases = len(cases)
    state = {'i': 0}

    def call():
        i = state['i']
        fn(*cases[i])
        state['i'] = (i + 1) % n_cases

    # Calibrate the number of calls per repeat to about target_s seconds.
    number = 1
    while True:
        t = timeit.timeit(call, number=number)
        if t >= target_s / 5 or number >= 1 << 20:
            break
        number *= 2
    number = max(1, int(number * target_s / max(t, 1e-9)))
    per_call = [t / number * 1e6 for t in timeit.repeat(call, number=number, repeat=repeat)]
    return min(per_call), statistics.median(per_call)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer repeats (smoke test)')
    args = parser.parse_args(argv)
    repeat, target = (3, 0.05) if args.quick else (7, 0.25)

    p = bm.RobotParams()
    rng = np.random.default_rng(0)
    xs = []
    for _ in range(64):
        x = np.empty(6)
        x[0::2] = rng.uniform(-np.pi, np.pi, 3)
        x[1::2] = rng.uniform(-3.0, 3.0, 3)
        xs.append(x)
    us = [rng.uniform(-20.0, 20.0, 2) for _ in xs]
    dt = 1e-3

    # The two implementations must agree before their speed means anything.
    for x, u in zip(xs, us):
        np.testing.assert_allclose(bm.x_dot(x, u, p), baseline_x_dot(x, u, p),
                                   rtol=1e-10, atol=1e-10)
        for ours, base in zip(bm.linearize(x, u, p), baseline_linearize(x, u, p)):
            np.testing.assert_allclose(ours, base, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(bm.rk4_step(x, u, dt, p), baseline_rk4_step(x, u, dt, p),
                                   rtol=1e-12, atol=1e-12)

    rows = [
        ('x_dot', bm.x_dot, baseline_x_dot, [(x, u, p) for x, u in zip(xs, us)]),
        ('linearize', bm.linearize, baseline_linearize, [(x, u, p) for x, u in zip(xs, us)]),
        ('rk4_step', bm.rk4_step, baseline_rk4_step, [(x, u, dt, p) for x, u in zip(xs, us)]),
    ]
    print(f'python {sys.version.split()[0]}, numpy {np.__version__}; '
          f'{repeat} repeats of ~{target:g} s each; times in us per call')
    print(f'{"function":<11} {"ours best":>10} {"ours med":>10} {"base best":>10} '
          f'{"base med":>10} {"base/ours":>10}')
    for name, ours, base, cases in rows:
        ob, om = _time(ours, cases, repeat, target)
        bb, bmed = _time(base, cases, repeat, target)
        print(f'{name:<11} {ob:10.2f} {om:10.2f} {bb:10.2f} {bmed:10.2f} {bmed / om:9.1f}x')
    print('baseline: numpy arrays + np.linalg.solve (x_dot); central differences of it '
          '(linearize); numpy-vector RK4 over it (rk4_step)')


if __name__ == '__main__':
    main()
