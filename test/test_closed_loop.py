"""The whole loop over DDS: sim_node, estimator_node, controller_node, setpoint player, recorder.

A short scenario (setpoint 1, then a step to the paper's a = 4 at t = 6 s) runs in one executor
and as separate processes; the loop converges, and the metrics computed from the recorded bag
equal those computed from the messages a live subscriber received.

No wall-clock bound on the runs (pytest-timeout off): ``run_scenario`` bounds every wait by
progress (the graph wait by the nodes' CPU use and a CPU budget, the run by its simulated clock,
which must not stop for 10 s), so a loaded machine makes these tests slower, not red.
"""
import json

import numpy as np
import pytest

from brachiation_experiments.analyze_cli import main as analyze_main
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
    for key in ('rmse', 'rmse_steady', 'u_peak', 'u_effort', 'estimation_rmse'):
        assert bag[key] == pytest.approx(live[key], rel=1e-12, abs=1e-15), key
    assert bag['settling_time_s'] == live['settling_time_s']
    assert bag['samples'] == live['samples']
    assert bag['riccati']['solves'] == live['riccati']['solves']


@pytest.mark.slow
@pytest.mark.timeout(0)
def test_closed_loop_in_one_executor(tmp_path, domain_id, capfd):
    # capfd, not capsys: rclpy's EventsExecutor calls faulthandler.enable(), which needs a
    # sys.stderr with a file descriptor (capsys's has none: io.UnsupportedOperation)
    scenario = validate_scenario(SHORT)
    result = run_scenario(scenario, tmp_path / 'run', progress=False, domain_id=domain_id,
                          collect=True)
    _check_converged(result.metrics)
    _assert_same_metrics(result.metrics, result.live_metrics)
    assert result.metrics['samples'] == 12001, 'one ground-truth sample per tick from t = 0'
    for name in ('metrics.json', 'report.md', 'states.png', 'estimation.png', 'animation.gif'):
        assert (tmp_path / 'run' / name).is_file(), name
    # the bag is readable by the stand-alone analysis, with the same numbers
    capfd.readouterr()
    assert analyze_main([str(result.bag_path), '--json']) == 0
    printed = json.loads(capfd.readouterr().out)
    assert printed['rmse'] == pytest.approx(result.metrics['rmse'], rel=1e-12)


# The two tests below start node processes, but the loop is lockstep (no wall-clock rate) and
# every wait is bounded by progress (run_scenario's stall patience: 10 s without simulated time),
# so they run in make test's parallel phase, beside another test (measured: both passed there
# beside test_closed_loop_in_one_executor, -n 2, load 4), not in its serial realtime phase.
@pytest.mark.slow
@pytest.mark.timeout(0)
def test_closed_loop_as_processes(tmp_path, domain_id):
    scenario = validate_scenario(SHORT)
    result = run_scenario(scenario, tmp_path / 'run', processes=True, progress=False,
                          domain_id=domain_id, collect=True, animate=False)
    _check_converged(result.metrics)
    _assert_same_metrics(result.metrics, result.live_metrics)
    for name in ('sim_node', 'estimator_node', 'controller_node'):
        assert (tmp_path / 'run' / 'params' / f'{name}.yaml').is_file()


@pytest.mark.slow
@pytest.mark.parametrize('processes', [False, True])
def test_ctrl_c_during_a_run_stops_the_nodes_and_closes_the_bag(tmp_path, domain_id, processes):
    import os
    import signal
    import subprocess
    import sys
    import time

    import yaml

    from brachiation_experiments.bag_analysis import run_data_from_bag

    scenario_file = tmp_path / 'long.yaml'
    scenario_file.write_text(yaml.safe_dump({**SHORT, 'duration': 20.0}))
    command = [sys.executable, '-m', 'brachiation_experiments.run', str(scenario_file),
               '--out', str(tmp_path / 'run')] + (['--processes'] if processes else [])
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, env=dict(os.environ))
    lines = []
    deadline = time.monotonic() + 180.0
    while time.monotonic() < deadline:   # wait for the first progress line (t = 2 s of 20)
        line = process.stdout.readline()
        lines.append(line)
        if 't =' in line:
            break
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 130, ''.join(lines) + output
    assert 'interrupted' in output and 'closed' in output
    assert (tmp_path / 'run' / 'bag' / 'metadata.yaml').is_file(), 'bag not closed'
    run = run_data_from_bag(tmp_path / 'run' / 'bag')
    assert run.t[-1] >= 1.99, 'everything up to the stop is in the bag'
    steps = np.diff(np.round(run.t * 1000).astype(int))
    assert np.all(steps == 1), 'no ground-truth sample lost before the stop'
    if processes:
        for name in ('sim_node', 'estimator_node', 'controller_node'):
            log = (tmp_path / 'run' / f'{name}.log').read_text()
            assert 'Traceback' not in log, log


@pytest.mark.slow
@pytest.mark.parametrize('executor_kind', ['single', 'events'])
def test_consecutive_runs_in_one_process_do_not_leak_into_each_other(tmp_path, domain_id,
                                                                     executor_kind):
    """A node of a finished run (the transient-local setpoint player) must not reach the next."""
    from brachiation_experiments.bag_analysis import run_data_from_bag

    first = validate_scenario({**SHORT, 'duration': 0.5, 'setpoints': SHORT['setpoints'][:1]})
    second = validate_scenario({**SHORT, 'name': 'second', 'duration': 1.5, 'setpoints': [
        {'t': 0.0, 'theta': ['pi/3', '2*pi/3', 'pi/2 - pi/3']}]})
    import gc

    gc.disable()  # a node kept alive only by a reference cycle must not matter either
    try:
        run_scenario(first, tmp_path / 'first', progress=False, domain_id=domain_id,
                     analyse=False, executor_kind=executor_kind)
        result = run_scenario(second, tmp_path / 'second', progress=False, domain_id=domain_id,
                              executor_kind=executor_kind, animate=False)
    finally:
        gc.enable()
    run = run_data_from_bag(result.bag_path)
    assert [s.theta for s in run.setpoints] == [second.setpoints[0].theta], \
        'the first run\'s setpoint reached the second run'
    error = np.abs(run.x[:, 0::2] - np.array(second.setpoints[0].theta))
    assert error[-1].max() < 0.5 * error[0].max(), 'not tracking its own setpoint'
