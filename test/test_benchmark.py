"""The robustness benchmark: its selection, its scores, Dask vs serial, a killed worker, the cache.

The quick selection runs here with 0.4 s runs instead of 15 s (the machinery is what is tested;
the 15 s quick benchmark is ``brachiation-benchmark --quick``): once serially in this process,
once on a 2-worker LocalCluster with one worker killed mid-run; every result must be equal.
"""
import dataclasses
import json
import os
import signal

import numpy as np
import pytest

from brachiation_benchmark import spec
from brachiation_benchmark.cli import main, make_client
from brachiation_benchmark.execute import ResultCache, run_dask, run_serial
from brachiation_benchmark.scoring import scores

SHORT_QUICK = dataclasses.replace(spec.QUICK, duration=0.4)


def _without_wall_time(results):
    return [{k: v for k, v in r.items() if k != 'wall_s'} for r in results]


def test_full_selection_has_the_issue_counts():
    cases = spec.cases(dataclasses.replace(spec.FULL, pairs=('ours+hinf',), tasks=('rest',)))
    counts = {c: sum(case.category == c for case in cases) for c in spec.CATEGORIES}
    assert counts == {'model': 12 * 21, 'angle_noise': 21 * 10, 'torque_noise': 21 * 10,
                      'actuator': 2 * 21, 'delay': 21, 'perturbation': 50, 'control_rate': 21,
                      'torque_limit': 21}
    assert len(spec.cases(spec.FULL)) == 16 * 2 * 827     # the issue's 15 pairs + ours+tuned
    assert spec.levels('control_rate')[0] == pytest.approx(50.0)
    assert spec.levels('control_rate')[-1] == pytest.approx(2000.0)
    assert spec.levels('torque_noise')[-1] == 20.0 and spec.levels('delay')[-1] == 0.04


def test_cases_become_scenarios_that_perturb_only_the_plant():
    from brachiation_experiments.offline_loop import loop_configs
    from brachiation_experiments.scenario import validate_scenario

    case = spec.Case('model', 'l2', 1.5, 0, 'offset', 'paper', 'ekf')
    configs = loop_configs(validate_scenario(case.scenario()))
    assert configs.sim.plant.l2 == 1.5 and configs.controller.model.l2 == 1.0
    assert configs.sim.initial_state[0] == pytest.approx(spec.SETPOINT[0] + 0.2)
    assert not configs.controller.use_feedforward and configs.controller.max_angle_error == 0.0
    assert configs.controller.integral_gain == (0.0, 0.0)
    assert configs.estimator.filter.theta == 0.0
    slow = loop_configs(validate_scenario(spec.Case('control_rate', 'control_rate', 50.0, 0,
                                                    'rest', 'ours', 'hinf').scenario()))
    assert slow.sim.step_size == pytest.approx(0.02) and slow.sim.substeps == 10
    variant = dataclasses.replace(case, filter='q01', filter_params='{"Q": [1e-8, 0.1, 1e-8, 0.1, '
                                  '1e-8, 0.1]}')
    tuned = loop_configs(validate_scenario(variant.scenario())).estimator.filter
    np.testing.assert_array_equal(np.diag(tuned.Q), [1e-8, 0.1, 1e-8, 0.1, 1e-8, 0.1])
    with pytest.raises(spec.BenchmarkSpecError, match='JSON'):
        spec.BenchmarkSpec(pairs=('ours+bad',), filter_variants=(('bad', '[1, 2]'),))
    pulses = spec.pulse_profile(3)
    assert len(pulses) == 6 and pulses == spec.pulse_profile(3)
    assert all(0.05 <= p['width'] <= 0.1 and abs(p['amplitude']) <= 60 for p in pulses)


def test_scores_count_a_noise_level_once_when_most_seeds_pass():
    cases = [spec.Case('angle_noise', 'angle_noise', sigma, seed, 'rest', 'ours', 'hinf')
             for sigma in (0.0, 0.01) for seed in range(4)] + \
        [spec.Case('delay', 'delay', d, 0, 'rest', 'ours', 'hinf') for d in (0.0, 0.01, 0.02)]
    passed = [True, True, True, False,      # sigma 0: 3/4 > 50 %  -> level passes
              True, True, False, False,     # sigma 0.01: 2/4, not > 50 % -> fails
              True, False, False]
    table = scores(cases, [{'success': p, 'strict': False, 'realaigym': p} for p in passed])
    entry = table['pairs']['ours+hinf']
    assert entry['categories'] == {'angle_noise': 0.5, 'delay': pytest.approx(1 / 3)}
    assert entry['overall'] == pytest.approx((0.5 + 1 / 3) / 2)
    assert entry['realaigym'] == {'overall': entry['overall'], 'categories': entry['categories']}
    assert entry['strict']['overall'] == 0.0


@pytest.fixture(scope='module')
def serial_quick():
    cases = spec.cases(SHORT_QUICK)
    return cases, run_serial(cases, ResultCache(None), progress=None)


@pytest.mark.slow
def test_dask_equals_serial_and_a_killed_worker_loses_no_result(serial_quick, tmp_path):
    cases, serial = serial_quick
    client = make_client(None, 2)
    killed = {}

    def kill_a_busy_worker(done, result):
        if killed:
            return
        processing = client.processing()
        busy = [worker for worker, keys in processing.items() if keys]
        if not busy:
            return
        pids = client.run(os.getpid, workers=busy[:1])
        address, pid = next(iter(pids.items()))
        killed['running'] = list(processing[address])
        os.kill(pid, signal.SIGKILL)

    cache = ResultCache(tmp_path / 'cache')
    try:
        results = run_dask(cases, cache, client, progress=None, on_result=kill_a_busy_worker)
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    assert killed.get('running'), 'no worker was killed while running a case'
    assert len(results) == len(cases) and all(r is not None for r in results)
    assert _without_wall_time(results) == _without_wall_time(serial)
    assert scores(cases, results) == scores(cases, serial)
    # a repeated benchmark is free: every result comes from the cache, no cluster needed
    assert run_dask(cases, cache, client=None, progress=None) == results


def test_cli_writes_scores_json_and_report(tmp_path):
    out = tmp_path / 'out'
    args = ['--serial', '--duration', '0.2', '--categories', 'delay,torque_limit', '--levels',
            '1', '--tasks', 'rest', '--pairs', 'ours+hinf,pd+fd']
    code = main(args + ['--out', str(out)])
    assert code == 0
    table = json.loads((out / 'scores.json').read_text())
    assert set(table['pairs']) == {'ours+hinf', 'pd+fd'}
    for entry in table['pairs'].values():
        assert set(entry['categories']) == {'delay', 'torque_limit'}
        assert 0.0 <= entry['overall'] <= 1.0
        for criterion in ('strict', 'realaigym'):
            assert set(entry[criterion]['categories']) == {'delay', 'torque_limit'}
            assert 0.0 <= entry[criterion]['overall'] <= 1.0
    assert (out / 'success.png').stat().st_size > 0 and (out / 'scores.png').stat().st_size > 0
    assert '| pair | overall |' in (out / 'report.md').read_text()
    assert len((out / 'results.jsonl').read_text().splitlines()) == 4
    assert main(['--pairs', 'nobody+hinf', '--out', str(out)]) == 2
    # an interrupted benchmark is reported from its cache; a pair with missing runs is left out
    (out / 'scores.json').unlink()
    assert main(args[:-2] + ['--pairs', 'ours+hinf,lqr+fd', '--out', str(out),
                             '--report-only']) == 0
    assert set(json.loads((out / 'scores.json').read_text())['pairs']) == {'ours+hinf'}
    assert 'lqr+fd' in (out / 'report.md').read_text()


def test_a_users_controller_plugs_in_through_the_factory_entry_point(tmp_path):
    from brachiation_benchmark.evaluate import run_case

    case = spec.Case('delay', 'delay', 0.0, 0, 'offset', 'mine', 'hinf',
                     controller_factory='brachiation_control.controller_factory:make_controller',
                     duration=0.3)
    ours = dataclasses.replace(case, controller='ours', controller_factory='')
    assert _without_wall_time([run_case(case.as_dict())]) == \
        _without_wall_time([run_case(ours.as_dict())])


def test_judge_takes_a_link_a_whole_turn_away_as_at_the_setpoint():
    from brachiation_benchmark.evaluate import judge
    from brachiation_experiments.offline_loop import run_offline
    from brachiation_experiments.scenario import validate_scenario

    case = spec.Case('model', 'm1', 1.0, 0, 'offset', 'ours', 'hinf', duration=0.3)
    offline = run_offline(validate_scenario(case.scenario()))
    at_setpoint = judge(offline, spec.SETPOINT)
    turned = judge(offline, np.array(spec.SETPOINT) + [0.0, -2 * np.pi, 2 * np.pi])
    assert turned['max_angle_error'] == pytest.approx(at_setpoint['max_angle_error'], abs=1e-12)
    assert 0.05 < at_setpoint['max_angle_error'] < 0.3       # 0.2 rad off at the start
    off_by_one = judge(offline, np.array(spec.SETPOINT) + [0.0, 0.0, 1.0])
    assert off_by_one['max_angle_error'] > 0.7
