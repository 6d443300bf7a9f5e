#!/usr/bin/env python3
"""Does sizing the cores by the robot (issue 21, item 2) slow the paper robot? Before/after ratios.

Run: ``.venv/bin/python bench/bench_multidof_overhead.py [--before /work/main]`` (about 1 min).
The same workload runs alternately on the sources of ``--before`` (a checkout without
``model.robot``, e.g. main) and on this tree, in fresh child processes (``PYTHONPATH`` selects the
sources; the venv is this tree's), ``ROUNDS`` times each, interleaved so that a change of machine
load hits both alike. Per round: the median over ``N`` calls of

- one controller tick, :meth:`HInfinityController.compute` (linearize, Riccati, gain, clip,
  integral action) along a recorded closed-loop run to the paper's setpoint 1;
- one estimator step, :meth:`StateEstimator.advance` on the same run's measurements;

and the ratio after / before is the median of the per-round ratios. Prints the load (``uptime``).
Nothing is written to ``bench/results.json`` (the lead measures those figures on the idle
machine).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROUNDS = 5
N = 2000
HERE = Path(__file__).resolve().parents[1]

_CHILD = r'''
import json, math, os, time
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
import numpy as np
from brachiation_model import RobotParams, rk4_step
from brachiation_control.controller_config import ControllerConfig
from brachiation_control.controller_factory import make_controller
from brachiation_estimator.estimator import EstimatorConfig, StateEstimator
N = int(os.environ['BENCH_N'])
params = RobotParams()
sp = (math.pi / 5, 2 * math.pi / 5, math.pi / 2 - math.pi / 5)
ctrl = make_controller(ControllerConfig())
ctrl.set_setpoint(sp)
x = np.array((sp[0] + 0.1, 0.0, sp[1] + 0.1, 0.0, sp[2] + 0.1, 0.0))
states, inputs = [], []
for k in range(N):
    u = ctrl.compute(x, k * 1e-3).u
    states.append(x.copy()); inputs.append(u.copy())
    x = rk4_step(x, u, 1e-3, params)
ctrl = make_controller(ControllerConfig()); ctrl.set_setpoint(sp)
tick = []
for k, s in enumerate(states):
    t0 = time.perf_counter_ns(); ctrl.compute(s, k * 1e-3); tick.append(time.perf_counter_ns() - t0)
est = StateEstimator(EstimatorConfig())
step = []
for k, (s, u) in enumerate(zip(states, inputs)):
    y = s[0::2].copy()
    t0 = time.perf_counter_ns(); est.advance(k * 1e-3, y, u); step.append(time.perf_counter_ns() - t0)
print(json.dumps({'tick_us': float(np.median(tick)) * 1e-3, 'step_us': float(np.median(step)) * 1e-3}))
'''


def _sources(tree: Path) -> str:
    return os.pathsep.join(str(p) for p in sorted((tree / 'src').iterdir())
                           if p.is_dir() and p.name != 'brachiation_msgs')


def _measure(tree: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=_sources(tree), BENCH_N=str(N), OPENBLAS_NUM_THREADS='1')
    out = subprocess.run([sys.executable, '-c', _CHILD], env=env, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--before', type=Path, default=Path('/work/main'),
                        help='checkout whose sources are "before" (default /work/main)')
    args = parser.parse_args(argv)
    print('load:', subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip())
    ratios = {'tick_us': [], 'step_us': []}
    for r in range(ROUNDS):
        before, after = _measure(args.before), _measure(HERE)
        for key in ratios:
            ratios[key].append(after[key] / before[key])
        print(f'round {r + 1}: controller tick {before["tick_us"]:.1f} -> {after["tick_us"]:.1f} '
              f'us, estimator step {before["step_us"]:.1f} -> {after["step_us"]:.1f} us')
    print(f'after / before (median of {ROUNDS} rounds): controller tick '
          f'{statistics.median(ratios["tick_us"]):.3f}, estimator step '
          f'{statistics.median(ratios["step_us"]):.3f}')
    print('load:', subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip())
    return 0


if __name__ == '__main__':
    sys.exit(main())
