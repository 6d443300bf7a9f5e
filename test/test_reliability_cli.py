"""Every CLI error is one line with exit 2, and leaves nothing partial behind (issue 22).

``brachiation-run`` with ``duration: 1.0e12``, ``--out`` an existing file or an unwritable path;
``brachiation-benchmark --controller`` with a module that is missing, raises or returns NaN
(the failing pair is recorded as failing, the other pairs run, the report is written); finite
but absurd numbers on the command line.
"""
import json
import sys
import textwrap

import numpy as np
import pytest

from brachiation_benchmark.cli import main as benchmark_main
from brachiation_experiments import run as run_module
from brachiation_experiments.analyze_cli import main as analyze_main

SCENARIO = textwrap.dedent("""\
    name: cli
    duration: {duration}
    setpoints: [{{t: 0.0, theta: [1.2566, 1.8850, 0.3142]}}]
    """)


def _one_line_error(capsys, prog):
    err = capsys.readouterr().err.strip()
    assert err.startswith(prog + ': ') and '\n' not in err and 'Traceback' not in err, err
    return err


def _scenario(tmp_path, duration='1.0'):
    path = tmp_path / 'cli.yaml'
    path.write_text(SCENARIO.format(duration=duration))
    return path


def test_run_with_an_absurd_duration_is_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / 'out' / 'run'
    assert run_module.main([str(_scenario(tmp_path, '1.0e12')), '--out', str(out)]) == 2
    assert 'duration' in _one_line_error(capsys, 'brachiation-run')
    assert not (tmp_path / 'out').exists()


def test_run_out_that_is_a_file_or_unwritable_is_one_line(tmp_path, capsys):
    scenario = str(_scenario(tmp_path))
    existing = tmp_path / 'a_file'
    existing.write_text('keep me')
    assert run_module.main([scenario, '--out', str(existing)]) == 2
    assert 'not a directory' in _one_line_error(capsys, 'brachiation-run')
    assert existing.read_text() == 'keep me'
    assert run_module.main([scenario, '--out', str(existing / 'below')]) == 2
    assert 'cannot write' in _one_line_error(capsys, 'brachiation-run')
    assert run_module.main([scenario, '--out', '/proc/brachiation-run-out']) == 2
    _one_line_error(capsys, 'brachiation-run')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['a_file', 'cli.yaml']


def test_a_run_that_fails_after_creating_its_directory_removes_it(tmp_path, capsys,
                                                                  monkeypatch):
    def failing_run(*args, **kwargs):
        raise run_module.RunError('the nodes did not connect (injected)')

    monkeypatch.setattr(run_module, '_run', failing_run)
    out = tmp_path / 'new' / 'deeper'
    assert run_module.main([str(_scenario(tmp_path)), '--out', str(out)]) == 2
    assert 'injected' in _one_line_error(capsys, 'brachiation-run')
    assert not (tmp_path / 'new').exists()
    given = tmp_path / 'given'          # a directory the user made: kept, emptied of ours
    given.mkdir()
    (given / 'notes.txt').write_text('mine')
    assert run_module.main([str(_scenario(tmp_path)), '--out', str(given)]) == 2
    assert sorted(p.name for p in given.iterdir()) == ['notes.txt']


def test_analyze_refuses_absurd_torque_limits_in_one_line(tmp_path, capsys):
    assert analyze_main([str(tmp_path), '--torque-limits', '1e308', '-1']) == 2
    assert 'torque-limits' in _one_line_error(capsys, 'brachiation-analyze')


@pytest.mark.parametrize('argv, what', [
    (['--workers', '100000000'], 'workers'),
    (['--seeds', '1000000000'], 'seeds'),
    (['--duration', '1e12'], 'duration'),
    (['--duration', 'nan'], 'duration'),
    (['--indices', '1,x'], 'indices'),
])
def test_benchmark_refuses_absurd_numbers_in_one_line(argv, what, tmp_path, capsys):
    assert benchmark_main(argv + ['--serial', '--out', str(tmp_path / 'b')]) == 2
    assert what in _one_line_error(capsys, 'brachiation-benchmark')
    assert not (tmp_path / 'b').exists()


USER_CONTROLLERS = textwrap.dedent("""\
    import numpy as np
    from brachiation_control.controller_factory import make_controller


    def raising(config):
        raise RuntimeError('my controller is broken')


    def nan(config):
        controller = make_controller(config)
        compute = controller.compute

        def compute_nan(*args, **kwargs):
            return compute(*args, **kwargs)._replace(u=np.array([np.nan, 0.0]))
        controller.compute = compute_nan
        return controller
    """)


def test_benchmark_records_failing_user_controllers_and_runs_the_others(tmp_path, capsys,
                                                                        monkeypatch):
    (tmp_path / 'user_controllers_22.py').write_text(USER_CONTROLLERS)
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / 'bench'
    code = benchmark_main([
        '--serial', '--duration', '0.2', '--categories', 'delay', '--levels', '1',
        '--tasks', 'rest', '--out', str(out),
        '--controller', 'gone=no_such_module_22:make',
        '--controller', 'raises=user_controllers_22:raising',
        '--controller', 'nans=user_controllers_22:nan',
        '--pairs', 'gone+hinf,raises+hinf,nans+hinf,ours+hinf'])
    err = capsys.readouterr().err
    assert code == 2 and 'Traceback' not in err, err
    failures = [line for line in err.splitlines() if line.startswith('brachiation-benchmark:')]
    assert len(failures) == 3, err
    for pair, reason in (('gone+hinf', 'no_such_module_22'), ('raises+hinf', 'broken'),
                         ('nans+hinf', 'non-finite')):
        assert any(pair in line and reason in line for line in failures), (pair, failures)
    table = json.loads((out / 'scores.json').read_text())
    assert set(table['pairs']) == {'gone+hinf', 'raises+hinf', 'nans+hinf', 'ours+hinf'}
    for pair in ('gone+hinf', 'raises+hinf', 'nans+hinf'):
        assert table['pairs'][pair]['overall'] == 0.0
    results = [json.loads(line) for line in (out / 'results.jsonl').read_text().splitlines()]
    errors = {r['case']['controller']: r['result'].get('error') for r in results}
    assert errors['ours'] is None and all(errors[name] for name in ('gone', 'raises', 'nans'))
    ours = next(r['result'] for r in results if r['case']['controller'] == 'ours')
    assert ours['max_angle_error'] is not None    # the other pair really ran
    assert (out / 'report.md').exists()
    # a failure is not cached: the fixed module runs again (here: still broken, still reported)
    assert not any('gone' in path.read_text() for path in (out / 'cache').glob('**/*.json'))
    assert np.isfinite(table['pairs']['ours+hinf']['overall'])


if __name__ == '__main__':   # pragma: no cover
    sys.exit(pytest.main([__file__, '-q']))
