"""Shell use without ros2cli: brachiation-setpoint against live nodes, brachiation-run --list and
its progress display, and an example in every command's --help."""
import io
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from brachiation_common import topics
from brachiation_experiments import setpoint_cli

BIN = Path(sys.executable).parent


def _run_cli(executor, args, timeout=60.0):
    """Run brachiation-setpoint in its own process while ``executor`` spins the nodes."""
    process = subprocess.Popen([str(BIN / 'brachiation-setpoint'), *args], env=dict(os.environ),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + timeout
    while process.poll() is None and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    if process.poll() is None:
        process.kill()
    out, err = process.communicate()
    return process.returncode, out, err


@pytest.mark.slow
@pytest.mark.realtime
def test_setpoint_command_waits_until_the_controller_applies_it(executor, ros_context):
    """The three nodes in real time (their defaults); also: sim_node's markers on a wall timer."""
    import rclpy
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray

    from brachiation_common.qos import LATCHED_QOS
    from brachiation_control.controller_node import ControllerNode
    from brachiation_estimator.estimator_node import EstimatorNode
    from brachiation_sim.sim_node import SimNode
    from brachiation_sim.urdf_cli import default_urdf

    nodes = [cls(context=ros_context) for cls in (SimNode, EstimatorNode, ControllerNode)]
    for node in nodes:
        executor.add_node(node)
    controller = nodes[2]
    watcher = rclpy.create_node('viz_watcher', context=ros_context)
    executor.add_node(watcher)
    markers, descriptions = [], []
    watcher.create_subscription(MarkerArray, topics.ROBOT_MARKERS, markers.append, 10)
    watcher.create_subscription(String, topics.ROBOT_DESCRIPTION, descriptions.append,
                                LATCHED_QOS)
    code, out, err = _run_cli(executor, ['0.63', '1.26', '0.94', '--timeout', '30'])
    assert code == setpoint_cli.EXIT_OK, out + err
    assert 'applied by controller_node' in out, out
    assert 'not an equilibrium of the passive joint' in err, 'warned before sending'
    np.testing.assert_array_equal(controller.controller.setpoint[0::2], [0.63, 1.26, 0.94])
    assert [d.data for d in descriptions] == [default_urdf()], 'latched robot_description'
    assert len(markers) >= 10, 'markers at 30 Hz of wall time while the CLI ran (> 1 s)'
    assert markers[-1].markers[1].header.frame_id == 'world'


def test_paper_a_gives_the_papers_setpoint():
    theta, timeout, ros_args = setpoint_cli._parse(['--paper-a', '4.5', '--ros-args', '-r',
                                                    'setpoint:=/robot1/setpoint'])
    assert theta == (math.pi / 4.5, 2 * math.pi / 4.5, math.pi / 2 - math.pi / 4.5)
    assert (timeout, ros_args) == (10.0, ['--ros-args', '-r', 'setpoint:=/robot1/setpoint'])


def test_angles_as_pi_expressions_give_an_exact_equilibrium():
    """The README's and --help's example: no warning (an exact passive equilibrium)."""
    from brachiation_model import RobotParams, is_passive_equilibrium

    theta, _, _ = setpoint_cli._parse(['pi/4', 'pi/2', 'pi/4'])
    assert theta == (math.pi / 4, math.pi / 2, math.pi / 4)
    assert is_passive_equilibrium(theta, RobotParams(), tol=1e-12)
    assert setpoint_cli._parse(['pi/5', '2*pi/5', 'pi/2 - pi/5'])[0] == \
        setpoint_cli.paper_setpoint(5.0)


def test_setpoint_command_without_a_controller_says_what_to_start(domain_id):
    result = subprocess.run([str(BIN / 'brachiation-setpoint'), '--paper-a', '4', '--timeout',
                             '0.5'], capture_output=True, text=True, env=dict(os.environ),
                            timeout=60)
    assert result.returncode == setpoint_cli.EXIT_NO_CONTROLLER
    assert 'no controller_node subscribes to /setpoint' in result.stderr
    assert 'start controller_node' in result.stderr


@pytest.mark.parametrize('args, message', [
    (['1', '2'], 'expected 3 angles'), ([], 'give three angles'),
    (['1', '2', '3', '--paper-a', '4'], 'one of the two'), (['--paper-a', '1.5'], '>= 2'),
    (['1', '2', 'nan'], 'finite'), (['--paper-a', '4', '--timeout', '0'], '--timeout'),
    (['1', '2', 'pj/4'], 'THETA3: not a number')])
def test_setpoint_command_rejects_bad_arguments(args, message, capsys):
    with pytest.raises(SystemExit) as stop:
        setpoint_cli.main(args)
    assert stop.value.code == setpoint_cli.EXIT_USAGE
    assert message in capsys.readouterr().err


def test_tracking_check_recovers_the_setpoint_modulo_two_pi():
    theta = setpoint_cli.paper_setpoint(4.0)
    x_hat = [0.9, 1.4, 0.5]
    error = [x_hat[0] - theta[0], 0.1, x_hat[1] - theta[1] + 2 * math.pi, 0.2,
             x_hat[2] - theta[2], 0.3]
    assert setpoint_cli.tracks(theta, x_hat, error)
    error[4] += 1e-6
    assert not setpoint_cli.tracks(theta, x_hat, error)
    assert not setpoint_cli.tracks(theta, x_hat, [])


def test_run_list_shows_every_shipped_scenario_with_its_description(capsys):
    from brachiation_experiments.run import main
    from conftest import CONFIG_DIR

    assert main(['--list']) == 0
    lines = capsys.readouterr().out.splitlines()
    names = sorted(path.stem for path in (CONFIG_DIR / 'scenarios').glob('*.yaml'))
    assert [line.split()[0] for line in lines] == names
    assert any(line.split(None, 1)[1] == 'paper setpoint 4' for line in lines
               if line.startswith('setpoint_4 '))
    assert main([]) == 2
    assert 'brachiation-run --list' in capsys.readouterr().err
    assert main(['no_such_scenario', '--out', 'unused']) == 2
    assert '--list' in capsys.readouterr().err


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_run_progress_bar_on_a_terminal_and_plain_lines_otherwise():
    from brachiation_experiments.progress import Progress

    terminal, pipe = _Terminal(), io.StringIO()
    for stream in (terminal, pipe):
        progress = Progress('demo', 40.0, stream=stream)
        for k in range(1, 41):
            progress.update(float(k), wall=4.0 * k)   # x0.25 real time
        progress.close()
    assert '\r' in terminal.getvalue(), 'a redrawn bar'
    assert 't = 40.00 / 40 s' in terminal.getvalue() and 'x0.25 real time' in terminal.getvalue()
    lines = pipe.getvalue().splitlines()
    assert len(lines) == 10, 'a line per tenth of the run'
    assert lines[0] == '  demo: t =   4.00 / 40 s ( 16.0 s wall, x0.25 real time, ETA  144 s)'


@pytest.mark.parametrize('module', ['brachiation_experiments.run',
                                    'brachiation_experiments.animation',
                                    'brachiation_experiments.setpoint_cli',
                                    'brachiation_sim.urdf_cli'])
def test_every_new_command_help_has_an_example(module, capsys):
    import importlib

    with pytest.raises(SystemExit) as stop:
        importlib.import_module(module).main(['--help'])
    assert stop.value.code == 0
    assert 'example' in capsys.readouterr().out


@pytest.mark.parametrize('executable', ['brachiation-animate', 'brachiation-setpoint',
                                        'brachiation-urdf'])
def test_new_console_scripts_are_installed(executable):
    assert (BIN / executable).is_file(), f'{executable} missing: re-run make venv'
