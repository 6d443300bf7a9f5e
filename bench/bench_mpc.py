#!/usr/bin/env python3
"""The MPC baseline's solve time per tick, against our H-infinity controller's tick, same run.

Usage: ``.venv/bin/python bench/bench_mpc.py [--duration 6] [--iterations 1,3] [--passes 3]``

The states are those of the benchmark's task ``rest``: from hanging at rest
(``[pi/2, 0, 0, 0, 0, 0]``) to ``theta_d = [pi/4, pi/2, pi/4]`` (a = 4) at 500 Hz, the plant
driven by the MPC with one real-time iteration (the default), noise-free. On every tick of that
run each controller's ``compute`` is timed on the same true state (``perf_counter_ns`` around
the call; the MPC rows with their own warm start, our controller with its own), the controllers
called in turn, so a load that comes and goes falls on every row alike. The run is repeated
``--passes`` times with new controllers (every pass computes exactly the same, the solvers being
deterministic): per tick the minimum over the passes is what the code costs (a tick preempted
in one pass is clean in another; the machine is shared), and the raw times of all passes are
printed too. The rows:

- ``ours``: :class:`HInfinityController` with its defaults (the benchmark's ``ours``);
- ``mpc sqp=K``: :class:`MpcController`, ``K`` SQP iterations (QPs) per tick (1: RTI).

Two phases: ``approach`` (the first 2 s: torques at the limits, active bounds in the QP) and
``hold`` (after 5 s: near the setpoint, no bound active). Printed: p50 and p99 per row and
phase, their ratios to ``ours`` in the same phase, and the highest rate at which a row's tick
fits its period at p99 (``1 / p99``: the tick alone; the node's messages and the filter come on
top). Prints only; ``bench/results.json`` is not written (its figures are measured on the idle
machine).
"""

import argparse
import math
import os
import time

import numpy as np

from brachiation_control import ControllerConfig, HInfinityController
from brachiation_control.mpc_controller import MpcController
from brachiation_model import RobotParams, rk4_step

SETPOINT = (math.pi / 4.0, math.pi / 2.0, math.pi / 4.0)
PERIOD = 0.002
PHASES = {'approach': (0.0, 2.0), 'hold': (5.0, math.inf)}


def _timed(controller, x, t):
    start = time.perf_counter_ns()
    out = controller.compute(x, t)
    return out, 1e-3 * (time.perf_counter_ns() - start)


def run(duration: float, iterations: list) -> dict:
    """One pass: the per-tick times [us] of every row, its failures, the final error."""
    params = RobotParams()
    rows = {'ours': HInfinityController(ControllerConfig())}
    for k in iterations:
        rows[f'mpc sqp={k}'] = MpcController(ControllerConfig(controller_type='mpc',
                                                              mpc_sqp_iterations=k))
    for controller in rows.values():
        controller.set_setpoint(SETPOINT)
    driver = f'mpc sqp={iterations[0]}'
    times = {name: [] for name in rows}
    x = np.array([math.pi / 2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    ticks = int(round(duration / PERIOD))
    failures = {name: 0 for name in rows}
    for k in range(ticks):
        t = k * PERIOD
        u = None
        for name, controller in rows.items():
            out, us = _timed(controller, x, t)
            times[name].append(us)
            failures[name] += not out.riccati_ok
            if name == driver:
                u = out.u
        x = rk4_step(x, u, PERIOD, params)
    error = np.abs(x[0::2] - np.asarray(SETPOINT)).max()
    return {'times': {n: np.array(v) for n, v in times.items()}, 'failures': failures,
            'final_error': float(error), 'compiled': rows[driver].problem.compiled}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=6.0, help='run length [s]')
    parser.add_argument('--iterations', default='1,3', help='SQP iterations per tick, a comma '
                        'list (the first drives the plant)')
    parser.add_argument('--passes', type=int, default=3, help='repetitions of the run')
    args = parser.parse_args()
    iterations = [int(v) for v in args.iterations.split(',')]
    load_before = os.getloadavg()
    passes = [run(args.duration, iterations) for _ in range(max(1, args.passes))]
    load_after = os.getloadavg()
    result = passes[0]
    names = list(result['times'])
    raw = {n: np.stack([p['times'][n] for p in passes]) for n in names}   # (passes, ticks)
    t = np.arange(raw['ours'].shape[1]) * PERIOD
    print(f'MPC solve time per tick vs our controller, task rest, 500 Hz, {args.duration:g} s, '
          f'{len(passes)} passes; load average {load_before[0]:.2f} -> {load_after[0]:.2f} '
          f'(1 min); linearisation compiled: {result["compiled"]}')
    print(f'final angle error of the MPC-driven run: {result["final_error"]:.2e} rad; failed '
          f'solves per pass: {result["failures"]}')
    for label, times in (('per-tick minimum over the passes', {n: v.min(0) for n, v in
                                                               raw.items()}),
                         ('raw, all passes', {n: v.ravel() for n, v in raw.items()})):
        print(f'-- {label}')
        print(f'{"phase":<9} {"row":<11} {"ticks":>6} {"p50 us":>9} {"p99 us":>9} '
              f'{"p50/ours":>9} {"p99/ours":>9} {"real time up to":>16}')
        for phase, (start, end) in PHASES.items():
            mask = (t >= start) & (t < end)
            if times['ours'].shape != t.shape:
                mask = np.tile(mask, len(passes))
            base = {q: np.percentile(times['ours'][mask], q) for q in (50, 99)}
            for name in names:
                p50, p99 = (np.percentile(times[name][mask], q) for q in (50, 99))
                print(f'{phase:<9} {name:<11} {int(mask.sum()):>6} {p50:>9.0f} {p99:>9.0f} '
                      f'{p50 / base[50]:>9.2f} {p99 / base[99]:>9.2f} {1e6 / p99:>12.0f} Hz')


if __name__ == '__main__':
    main()
