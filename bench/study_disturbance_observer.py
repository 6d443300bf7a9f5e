#!/usr/bin/env python3
"""Study of the estimator's disturbance-torque state under angle noise and a wrong model.

Run: ``.venv/bin/python bench/study_disturbance_observer.py [CANDIDATES.json|-] [tuned|held|all]``
(``-``: the built-in :data:`CANDIDATES`; 4 filters x 9 conditions, about 10 min on an idle core;
a JSON file or ``{...}`` text of candidates in its place)

Each condition is one offline run (:func:`brachiation_experiments.offline_loop.run_offline`,
the nodes' cores as the lockstep graph): hanging start at rest, two passive-equilibrium
setpoints, 500 Hz, angle noise sigma, one plant parameter scaled (the controller and the
estimator keep the nominal model). Per (condition, filter) it prints the whole-run estimation
RMSE of the rates (max over the joints) [rad/s] and the steady angle RMSE (max over the joints,
last 3 s of each setpoint) [rad]. ``tuned`` conditions are the ones the candidates were chosen
on; ``held`` ones were not looked at while choosing. Results: docs/estimator.md, "Disturbance
observer".
"""
import os
import sys

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import json  # noqa: E402
import math  # noqa: E402

from brachiation_experiments.analysis import compute_metrics  # noqa: E402
from brachiation_experiments.offline_loop import run_offline  # noqa: E402
from brachiation_experiments.scenario import validate_scenario  # noqa: E402

SEGMENT = 10.0   # s per setpoint
SETPOINTS_TUNED = ([0.519, 0.359, math.pi / 2 - 0.519], [0.912, 1.682, math.pi / 2 - 0.912])
SETPOINTS_HELD = ([0.503, -0.674, math.pi / 2 - 0.503], [1.001, 0.559, math.pi / 2 - 1.001])

#: (name, plant overrides, sigma, seed, setpoints)
TUNED = [
    ('I x1.6, s=1e-3', {'inertia_scale': [1.6] * 3}, 1e-3, 0, SETPOINTS_TUNED),
    ('m x1.3, s=1e-3', {'mass_scale': [1.3] * 3}, 1e-3, 0, SETPOINTS_TUNED),
    ('nominal, s=1e-3', {}, 1e-3, 0, SETPOINTS_TUNED),
]
HELD = [
    ('m3 x1.6, s=1e-3', {'mass_scale': [1.0, 1.0, 1.6]}, 1e-3, 1, SETPOINTS_HELD),
    ('m1 x0.4, s=1e-3', {'mass_scale': [0.4, 1.0, 1.0]}, 1e-3, 1, SETPOINTS_HELD),
    ('m2 x1.6, s=7e-4', {'mass_scale': [1.0, 1.6, 1.0]}, 7e-4, 2, SETPOINTS_HELD),
    ('I1 x1.6, s=1e-3', {'inertia_scale': [1.6, 1.0, 1.0]}, 1e-3, 1, SETPOINTS_HELD),
    ('I3 x0.4, s=5e-4', {'inertia_scale': [1.0, 1.0, 0.4]}, 5e-4, 2, SETPOINTS_HELD),
    ('I2 x1.6, s=1e-3', {'inertia_scale': [1.0, 1.6, 1.0]}, 1e-3, 3, SETPOINTS_HELD),
]

CANDIDATES = {
    'tuned': {'Q': [1e-8, 1e-2] * 3, 'R': [1e-3] * 3, 'theta': 0.0, 'bias_time_constant': 1.0,
              'parameter_Q': 0.0},
    'd1': {'Q': [1e-8, 1e-2] * 3, 'R': [1e-3] * 3, 'theta': 0.0, 'disturbance_Q': [1.0] * 3,
           'parameter_Q': 0.0},
    'default': {},
    'p': {'Q': [1e-8, 1e-2] * 3, 'R': [1e-5] * 3, 'theta': 0.0, 'parameter_Q': 1e-3},
}
"""The filters of the table in docs/estimator.md (estimator-node overrides); ``p`` is
``FilterConfig.mismatch()``; ``tuned`` and ``d1`` set ``parameter_Q`` 0 explicitly."""


def scenario(plant, sigma, seed, setpoints, estimator):
    return validate_scenario({
        'name': 'study', 'duration': SEGMENT * len(setpoints), 'control_period': 0.002,
        'sim_substeps': 2, 'initial_state': [math.pi / 2, 0, 0, 0, 0, 0],
        'setpoints': [{'t': SEGMENT * i, 'theta': list(s)} for i, s in enumerate(setpoints)],
        'plant': plant, 'noise': {'angle_sigma': sigma, 'seed': seed}, 'estimator': estimator})


def measure(condition, estimator):
    _, plant, sigma, seed, setpoints = condition
    metrics = compute_metrics(run_offline(scenario(plant, sigma, seed, setpoints, estimator)).run,
                              steady_window=3.0)
    rates = max(metrics['estimation_rmse'][i] for i in (1, 3, 5))
    steady = max(metrics['rmse_steady'][i] for i in (0, 2, 4))
    return rates, steady


def main(argv):
    candidates = CANDIDATES
    if argv and argv[0] != '-':
        text = argv[0] if argv[0].lstrip().startswith('{') else open(argv[0]).read()
        candidates = json.loads(text)
    which = argv[1] if len(argv) > 1 else 'all'
    conditions = [('tuned', c) for c in TUNED] * (which in ('tuned', 'all')) \
        + [('held', c) for c in HELD] * (which in ('held', 'all'))
    for group, condition in conditions:
        for name, estimator in candidates.items():
            rates, steady = measure(condition, estimator)
            ok = '✓' if rates <= 1e-2 and steady <= 1e-3 else '✗'
            print(f'{group:5s} | {condition[0]:16s} | {name:12s} | rates {rates:.2e} rad/s | '
                  f'steady {steady:.2e} rad | {ok}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
