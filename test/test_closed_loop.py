"""The whole loop over DDS: sim_node, estimator_node, controller_node, setpoint player, recorder.

A short scenario (setpoint 1, then a step to the paper's a = 4 at t = 6 s) runs in one executor
and as separate processes; the loop converges, and the metrics computed from the recorded bag
equal those computed from the messages a live subscriber received.
"""
import json

import pytest

from brachiation_experiments.analyze import main as analyze_main
from brachiation_experiments.run import run_scenario
from brachiation_experiments.scenario import validate_scenario

SHORT = {
    'name': 'closed_loop_test', 'duration': 12.0, 'control_period': 0.001,
    'time_mode': 'lockstep',
    'setpoints': [{'t': 0.0, 'theta': ['pi/5', '2*pi/5', 'pi/2 - pi/5']},
                  {'t': 6.0, 'theta': ['pi/4', '2*pi/4', 'pi/2 - pi/4']}],
}


def _check_converged(metrics):
    assert metrics['unactuated_converged'], metrics
    assert all(s is not None and s <= 5.0 for s in metrics['settling_time_s']), \
        metrics['settling_time_s']
    assert metrics['riccati']['failures'] == 0
    assert metrics['riccati']['solves'] >= 11990
    assert max(metrics['u_peak'][0] / 200.0, metrics['u_peak'][1] / 300.0) <= 1.0
    assert all(e < 1e-4 for e in metrics['estimation_rmse'][0::2]), metrics['estimation_rmse']
    assert all(e < 1e-3 for e in metrics['estimation_rmse'][1::2]), metrics['estimation_rmse']
    assert metrics['chatter_fraction'] < 0.01


def _assert_same_metrics(bag, live):
    for key in ('rmse', 'rmse_steady', 'u_peak', 'u_energy', 'estimation_rmse'):
        assert bag[key] == pytest.approx(live[key], rel=1e-12, abs=1e-15), key
    assert bag['settling_time_s'] == live['settling_time_s']
    assert bag['samples'] == live['samples']
    assert bag['riccati']['solves'] == live['riccati']['solves']


@pytest.mark.slow
def test_closed_loop_in_one_executor(tmp_path, domain_id, capsys):
    scenario = validate_scenario(SHORT)
    result = run_scenario(scenario, tmp_path / 'run', progress=False, domain_id=domain_id,
                          collect=True)
    _check_converged(result.metrics)
    _assert_same_metrics(result.metrics, result.live_metrics)
    assert result.metrics['samples'] == 12001, 'one ground-truth sample per tick from t = 0'
    for name in ('metrics.json', 'report.md', 'states.png', 'estimation.png'):
        assert (tmp_path / 'run' / name).is_file(), name
    # the bag is readable by the stand-alone analysis, with the same numbers
    capsys.readouterr()
    assert analyze_main([str(result.bag_path), '--json']) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed['rmse'] == pytest.approx(result.metrics['rmse'], rel=1e-12)


@pytest.mark.slow
def test_closed_loop_as_processes(tmp_path, domain_id):
    scenario = validate_scenario(SHORT)
    result = run_scenario(scenario, tmp_path / 'run', processes=True, progress=False,
                          domain_id=domain_id, collect=True)
    _check_converged(result.metrics)
    _assert_same_metrics(result.metrics, result.live_metrics)
    for name in ('sim_node', 'estimator_node', 'controller_node'):
        assert (tmp_path / 'run' / 'params' / f'{name}.yaml').is_file()
