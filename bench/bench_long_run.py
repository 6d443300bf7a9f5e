#!/usr/bin/env python3
"""A 10-minute simulated lockstep run: no growth of memory or tick time (a figure, not a test).

Usage: ``.venv/bin/python bench/bench_long_run.py [--minutes 10] [--tracemalloc-minutes 0.5]``

The offline loop of the nodes' cores (:class:`brachiation_experiments.offline_loop.OfflineLoop`,
the lockstep loop of the three nodes without DDS; it keeps nothing per tick) runs the paper's
setpoint 4 pair alternating every 10 s, with the filter's angle noise, for ``--minutes`` of
simulated time. Every 10 s of simulated time: the process's resident memory (RSS, /proc) and the
mean CPU time (``time.process_time``: this process only, so other jobs on the machine hardly
change it) and wall time per tick over those 10 s. Growth is read as the slope of a
least-squares line over the second half of the run (the first minutes include warm-up: caches,
LAPACK workspaces), and as the ratio of the last minute's CPU time per tick to the second
minute's (the wall time follows the machine's load and is reported beside it). Then a shorter run
under ``tracemalloc`` gives the Python-level allocations that survive (net growth between its
first and last snapshot, the largest sites). Merged into ``bench/results.json`` under
``long_run``.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import tracemalloc

import numpy as np

from brachiation_experiments.offline_loop import OfflineLoop
from brachiation_experiments.scenario import validate_scenario
from results_io import merge_results

WINDOW = 10.0   # [s] of simulated time per sample


def _scenario(minutes: float):
    a, b = ['pi/3', '2*pi/3', 'pi/2 - pi/3'], ['pi/3.8', '2*pi/3.8', 'pi/2 - pi/3.8']
    duration = 60.0 * minutes
    setpoints = [{'t': WINDOW * k, 'theta': a if k % 2 == 0 else b}
                 for k in range(int(duration / WINDOW))]
    return validate_scenario({'name': 'long_run', 'duration': duration, 'setpoints': setpoints,
                              'noise': {'angle_sigma': 1e-3, 'seed': 1}})


def _rss_mb() -> float:
    with open('/proc/self/statm') as statm:
        return int(statm.read().split()[1]) * os.sysconf('SC_PAGE_SIZE') / 2**20


def _ticks(loop: OfflineLoop, count: int) -> tuple[float, float]:
    """Run ``count`` ticks; the mean CPU and wall time per tick [us]."""
    cpu, wall = time.process_time(), time.perf_counter()
    for _ in range(count):
        loop.tick()
    return ((time.process_time() - cpu) / count * 1e6,
            (time.perf_counter() - wall) / count * 1e6)


def long_run(minutes: float) -> dict:
    scenario = _scenario(minutes)
    loop = OfflineLoop(scenario)
    per_window = int(round(WINDOW / scenario.control_period))
    windows = int(round(scenario.duration / WINDOW))
    t, rss, tick_us, wall_us = [], [], [], []
    for k in range(windows):
        cpu, wall = _ticks(loop, per_window)
        tick_us.append(cpu)
        wall_us.append(wall)
        t.append((k + 1) * WINDOW)
        rss.append(_rss_mb())
        print(f't = {t[-1]:5.0f} s  RSS {rss[-1]:7.2f} MB  tick {cpu:6.1f} us CPU, '
              f'{wall:6.1f} us wall', flush=True)
    half = len(t) // 2
    slope = float(np.polyfit(t[half:], rss[half:], 1)[0]) * 60.0   # MB per simulated minute
    per_minute = int(60.0 / WINDOW)
    second = float(np.mean(tick_us[per_minute:2 * per_minute]))
    last = float(np.mean(tick_us[-per_minute:]))
    state = loop.sim.state
    return {'simulated_s': scenario.duration, 'ticks': windows * per_window,
            'rss_mb_first_window': round(rss[0], 2), 'rss_mb_last': round(rss[-1], 2),
            'rss_mb_max': round(max(rss), 2),
            'rss_slope_second_half_mb_per_min': round(slope, 4),
            'tick_cpu_us_second_minute': round(second, 1),
            'tick_cpu_us_last_minute': round(last, 1),
            'tick_cpu_ratio_last_to_second_minute': round(last / second, 3),
            'tick_cpu_slope_second_half_us_per_min': round(
                float(np.polyfit(t[half:], tick_us[half:], 1)[0]) * 60.0, 3),
            'finite_and_bounded_state': bool(np.all(np.isfinite(state))
                                              and np.all(np.abs(state) < 100.0)),
            'rss_mb_series': [round(v, 2) for v in rss],
            'tick_cpu_us_series': [round(v, 1) for v in tick_us],
            'tick_wall_us_series': [round(v, 1) for v in wall_us]}


def traced_run(minutes: float) -> dict:
    scenario = _scenario(minutes)
    loop = OfflineLoop(scenario)
    per_window = int(round(WINDOW / scenario.control_period))
    _ticks(loop, per_window)              # warm-up outside the trace
    tracemalloc.start(1)   # one frame: the allocation site (deeper stacks multiply the cost)
    first = tracemalloc.take_snapshot()
    for _ in range(int(round(scenario.duration / WINDOW)) - 1):
        _ticks(loop, per_window)
    last = tracemalloc.take_snapshot()
    tracemalloc.stop()
    diff = last.compare_to(first, 'lineno')
    net = sum(d.size_diff for d in diff)
    return {'simulated_s': scenario.duration - WINDOW, 'net_python_bytes': int(net),
            'largest_sites': [f'{d.traceback[0].filename.rsplit("/", 1)[-1]}:'
                              f'{d.traceback[0].lineno} {d.size_diff:+d} B'
                              for d in sorted(diff, key=lambda d: -abs(d.size_diff))[:5]]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--minutes', type=float, default=10.0, help='simulated minutes')
    parser.add_argument('--tracemalloc-minutes', type=float, default=0.5,
                        help='simulated minutes under tracemalloc (0: skip)')
    args = parser.parse_args()
    started = time.perf_counter()
    result = {'long_run': long_run(args.minutes), 'load_average_1min': os.getloadavg()[0]}
    if args.tracemalloc_minutes > 0:
        result['tracemalloc'] = traced_run(args.tracemalloc_minutes)
    result['wall_s'] = round(time.perf_counter() - started, 1)
    summary = {k: v for k, v in result['long_run'].items() if not k.endswith('_series')}
    print(summary, result.get('tracemalloc'), f'wall {result["wall_s"]} s')
    merge_results({'long_run': result})
    return 0


if __name__ == '__main__':
    sys.exit(main())
