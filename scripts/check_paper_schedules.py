#!/usr/bin/env python3
"""Noise-free check of the paper's 8 schedules offline, with optional estimator overrides.

Usage: ``.venv/bin/python scripts/check_paper_schedules.py ['{"Q": [...]}'] [schedules]``

Runs ``config/scenarios/setpoint_<k>.yaml`` through :func:`run_offline` (the nodes' cores, as the
lockstep graph), with the given estimator-node overrides, and prints per schedule the settling
time of every segment, the steady RMSE of the angles and the estimation RMSE of angles and rates
(the lead's acceptance for a tuning: settling <= 3 s after every step, steady angle RMSE <= 1e-6
rad, estimation RMSE <= 1e-4 rad / 1e-3 rad/s).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from brachiation_experiments.analysis import compute_metrics
from brachiation_experiments.offline_loop import run_offline
from brachiation_experiments.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / 'config' / 'scenarios'


def main(argv: list[str]) -> int:
    overrides = json.loads(argv[0]) if argv else {}
    schedules = [int(k) for k in argv[1].split(',')] if len(argv) > 1 else range(1, 9)
    worst_settling, worst_rmse = 0.0, 0.0
    for k in schedules:
        scenario = load_scenario(SCENARIOS / f'setpoint_{k}.yaml')
        scenario = scenario.with_changes(estimator={**scenario.estimator, **overrides})
        metrics = compute_metrics(run_offline(scenario).run)
        settling = metrics['settling_time_s']
        rmse = max(metrics['rmse_steady'][i] for i in (0, 2, 4))
        worst_settling = max([worst_settling] + [s if s is not None else float('inf')
                                                 for s in settling])
        worst_rmse = max(worst_rmse, rmse)
        estimation = metrics['estimation_rmse']
        print(f'setpoint_{k}: settling {settling} s, steady angle RMSE {rmse:.3g} rad, '
              f'estimation RMSE angles {max(estimation[0::2]):.3g} rad, '
              f'rates {max(estimation[1::2]):.3g} rad/s', flush=True)
    print(f'worst settling {worst_settling:.3f} s, worst steady angle RMSE {worst_rmse:.3g} rad')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
