"""The command line every node shares (brachiation_common.node_main): --help lists the declared
parameters; missing, broken or misaddressed params files are reported."""
import importlib
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from brachiation_common.node_main import EXIT_USAGE

NODES = {'sim_node': 'brachiation_sim.sim_node',
         'estimator_node': 'brachiation_estimator.estimator_node',
         'controller_node': 'brachiation_control.controller_node',
         'setpoint_player': 'brachiation_experiments.setpoint_player'}


def _main(executable, *argv):
    return importlib.import_module(NODES[executable]).main([executable, *argv])


def _assert_help(executable, text):
    for spec in importlib.import_module(NODES[executable]).PARAMETER_SPECS:
        assert f'  {spec.name} ({spec.default!r})' in text, spec.name
        assert spec.description in text, spec.name
    assert 'usage: ' + executable in text


def test_help_of_the_installed_executable_exits_0():
    script = Path(sys.executable).parent / 'sim_node'
    result = subprocess.run([str(script), '--help'], capture_output=True, text=True, timeout=60,
                            env=dict(os.environ))
    assert result.returncode == 0, result.stderr
    _assert_help('sim_node', result.stdout)


@pytest.mark.parametrize('executable', sorted(NODES))
def test_help_prints_every_parameter_and_exits_0(executable, capsys):
    assert _main(executable, '--help') == 0    # the executable's main(), before any ROS init
    _assert_help(executable, capsys.readouterr().out)


def test_missing_params_file_is_a_one_line_error(capsys, tmp_path):
    assert _main('sim_node', '--ros-args', '--params-file', str(tmp_path / 'no.yaml')) == \
        EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert err.count('\n') == 0 and 'no.yaml' in err and 'No such file' in err, err


@pytest.mark.parametrize('text, reason', [('sim_node: [\n', 'not valid YAML'),
                                          ('- 1\n- 2\n', 'expected a mapping')])
def test_broken_params_file_is_a_one_line_error(capsys, tmp_path, text, reason):
    path = tmp_path / 'broken.yaml'
    path.write_text(text)
    assert _main('controller_node', '--ros-args', '--params-file', str(path)) == EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert err.count('\n') == 0 and reason in err and str(path) in err, err


def test_params_file_for_another_node_is_reported(capsys, tmp_path, domain_id):
    path = tmp_path / 'other.yaml'
    path.write_text('estimator_node:\n  ros__parameters:\n    theta: 0.5\n')
    # a bad -p ends the node right after start-up: the test needs only the report
    assert _main('sim_node', '--ros-args', '--params-file', str(path),
                 '-p', 'step_size:=-1.0') == EXIT_USAGE
    err = capsys.readouterr().err
    assert "no section for node 'sim_node'" in err and 'estimator_node' in err, err
    # '/**' and the remapped name are sections for the node
    path.write_text('/**:\n  ros__parameters:\n    step_size: -1.0\n')
    assert _main('sim_node', '--ros-args', '--params-file', str(path)) == EXIT_USAGE
    path.write_text('other_sim:\n  ros__parameters:\n    step_size: -1.0\n')
    assert _main('sim_node', '--ros-args', '-r', '__node:=other_sim', '--params-file',
                 str(path)) == EXIT_USAGE
    assert 'no section' not in capsys.readouterr().err


@pytest.mark.parametrize('values, field', [
    ({'times': [0.0], 'thetas': [1e308, 0.0, 1e308]}, 'thetas'),
    ({'times': [0.0], 'thetas': [math.nan, 0.0, 0.0]}, 'thetas'),
    ({'times': [0.0, math.inf], 'thetas': [0.0] * 6}, 'times')])
def test_setpoint_player_checks_its_schedule_as_the_controller_does(values, field):
    from brachiation_common.parameters import NodeParameterError
    from brachiation_experiments.setpoint_player import schedule_from_parameters

    with pytest.raises(NodeParameterError, match=field):
        schedule_from_parameters({'scenario': '', **values})
