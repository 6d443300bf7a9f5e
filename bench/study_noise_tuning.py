#!/usr/bin/env python3
"""Noise-tuning study of the estimator (investigation; the defaults are not changed by it).

Run: ``.venv/bin/python bench/study_noise_tuning.py [out.json]`` (about 10 minutes on the 2-core
VM; not part of ``make bench``). For each candidate (Q_rate, theta, R scale) it reports the pooled
rate RMSE [rad/s] over t >= 1 s of open-loop estimation runs (:func:`run_estimation`, PD feedback
on the estimate from hanging down) on

- the tuning conditions: sigma = 1e-3 rad, seed 0, setpoint a = 5, nominal and +30 % plant;
- held-out conditions: sigma in {5e-4, 2e-3}, seeds {1, 2}, setpoints a in {4, 3.5};
- noise-free runs (a in {5, 4}), to see what a tuning costs without noise;

and, for a few candidates, the closed loop with the real H-infinity controller acting on the
estimate (angle tracking RMSE and rate RMSE, from setpoint 1 + 0.1 rad). "+30 %" is the plant
``RobotParams().scaled(inertia_scale=1.3, mass_scale=1.3)``; the filter keeps the nominal model.
Results in docs/estimator.md, "Noise tuning study".
"""
import os
import sys

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import json  # noqa: E402
import math  # noqa: E402

import numpy as np  # noqa: E402

from brachiation_control.controller_config import ControllerConfig  # noqa: E402
from brachiation_control.hinf_controller import HInfinityController  # noqa: E402
from brachiation_estimator import FilterConfig  # noqa: E402
from brachiation_experiments.estimation_study import rmse, run_estimation  # noqa: E402
from brachiation_model import TORQUE_LIMITS, RobotParams, equilibrium_torque  # noqa: E402

DT = 1e-3                    # s
N_OPEN, N_CLOSED = 3000, 4000
NOMINAL = RobotParams()
HEAVY = NOMINAL.scaled(inertia_scale=(1.3,) * 3, mass_scale=(1.3,) * 3)
PLANTS = (('nominal', NOMINAL), ('+30%', HEAVY))
HANGING = (math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0)
LIMITS = np.array(TORQUE_LIMITS)   # N m

TUNE = [(plant, 1e-3, 0, 5.0) for _, plant in PLANTS]
HELD_OUT = [(plant, sigma, seed, a) for _, plant in PLANTS for sigma in (5e-4, 2e-3)
            for seed in (1, 2) for a in (4.0, 3.5)]
NOISE_FREE = [(plant, 0.0, 0, a) for _, plant in PLANTS for a in (5.0, 4.0)]
CANDIDATES = ([(q, th, 1.0) for q in (1e-4, 1e-3, 1e-2, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0)
               for th in (0.0, 10.0)]
              + [(1.0, 0.0, 4.0), (3.0, 0.0, 4.0), (1.0, 0.0, 0.25), (1e-2, 10.0, 4.0)])
CLOSED_LOOP = [(1.0, 10.0, 1.0), (1.0, 0.0, 1.0), (0.3, 10.0, 1.0), (0.3, 0.0, 1.0),
               (0.1, 10.0, 1.0)]


def setpoint(a):
    """The paper's setpoint family [rad]."""
    return np.array([math.pi / a, 2 * math.pi / a, math.pi / 2 - math.pi / a])


def config(q_rate, theta, r_scale):
    return FilterConfig(Q=(1e-8, q_rate) * 3, R=r_scale * 1e-6, theta=theta)


def pd_feedback(theta_d):
    u_eq = equilibrium_torque(theta_d, NOMINAL)
    return lambda t, x: np.clip(u_eq + 40.0 * (theta_d[:2] - x[[0, 2]]) - 10.0 * x[[1, 3]],
                                -LIMITS, LIMITS)


def open_loop_rmse(cfg, plant, sigma, seed, a):
    run = run_estimation(cfg, plant, HANGING, pd_feedback(setpoint(a)), DT, N_OPEN,
                         noise_std=sigma, seed=seed)
    return rmse(run, 1.0)


def closed_loop(cfg, plant, sigma, a=5.0):
    """(angle tracking RMSE [rad], rate RMSE [rad/s]) over t >= 1 s, H-infinity controller."""
    controller = HInfinityController(ControllerConfig(control_period=DT))
    theta_d = setpoint(a)
    controller.set_setpoint(theta_d)
    x0 = [theta_d[0] + 0.1, 0.0, theta_d[1] + 0.1, 0.0, theta_d[2] + 0.1, 0.0]
    run = run_estimation(cfg, plant, x0, lambda t, x: controller.compute(x).u, DT, N_CLOSED,
                         noise_std=sigma, seed=0)
    late = run.t >= 1.0
    tracking = float(np.sqrt(np.mean((run.x_true[late][:, 0::2] - theta_d) ** 2)))
    return tracking, rmse(run, 1.0)


def main(out_path=None):
    rows = []
    for candidate in CANDIDATES:
        cfg = config(*candidate)
        row = {'q_rate': candidate[0], 'theta': candidate[1], 'r_scale': candidate[2],
               'tune': [open_loop_rmse(cfg, *c) for c in TUNE],
               'held_out': [open_loop_rmse(cfg, *c) for c in HELD_OUT],
               'noise_free': [open_loop_rmse(cfg, *c) for c in NOISE_FREE]}
        rows.append(row)
        held = np.array(row['held_out'])
        print(f"Q_rate={candidate[0]:g} theta={candidate[1]:g} R x{candidate[2]:g}: "
              f"tune {row['tune'][0]:.3f} / {row['tune'][1]:.3f}, held-out max nominal "
              f"{held[:8].max():.3f} +30% {held[8:].max():.3f}, noise-free +30% "
              f"{max(row['noise_free'][2:]):.3f} rad/s", flush=True)
    closed = []
    for candidate in CLOSED_LOOP:
        cfg = config(*candidate)
        result = {f'{name} sigma={sigma:g}': closed_loop(cfg, plant, sigma)
                  for name, plant in PLANTS for sigma in (0.0, 1e-3)}
        closed.append({'candidate': candidate, 'closed_loop': result})
        print(f'closed loop {candidate}: ' + ', '.join(
            f'{k}: track {v[0]:.2e} rad, rates {v[1]:.2e} rad/s' for k, v in result.items()),
            flush=True)
    if out_path:
        with open(out_path, 'w') as f:
            json.dump({'open_loop': rows, 'closed_loop': closed}, f, indent=1)


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else None)
