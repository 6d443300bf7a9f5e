"""config/<node>.yaml equals each node's declared defaults, and starts the node."""
import importlib

import pytest
import yaml

from conftest import CONFIG_DIR

NODES = [('sim_node', 'brachiation_sim.sim_node', 'SimNode', 'sim.yaml'),
         ('estimator_node', 'brachiation_estimator.estimator_node', 'EstimatorNode',
          'estimator.yaml'),
         ('controller_node', 'brachiation_control.controller_node', 'ControllerNode',
          'controller.yaml'),
         ('planner_node', 'brachiation_planner.planner_node', 'PlannerNode', 'planner.yaml'),
         ('state_machine_node', 'brachiation_planner.state_machine_node', 'StateMachineNode',
          'state_machine.yaml')]


def _flatten(tree, prefix=''):
    for key, value in tree.items():
        if isinstance(value, dict):
            yield from _flatten(value, f'{prefix}{key}.')
        else:
            yield f'{prefix}{key}', value


@pytest.mark.parametrize('node_name, module, cls, filename', NODES)
def test_yaml_equals_declared_defaults(node_name, module, cls, filename):
    specs = importlib.import_module(module).PARAMETER_SPECS
    values = yaml.safe_load((CONFIG_DIR / filename).read_text())[node_name]['ros__parameters']
    flat = dict(_flatten(values))
    defaults = {spec.name: spec.default for spec in specs}
    assert set(flat) == set(defaults), 'run scripts/gen_node_configs.py'
    for name, value in flat.items():
        assert type(value) is type(defaults[name]), f'{name}: {value!r} vs {defaults[name]!r}'
        if isinstance(value, (str, bool)):
            assert value == defaults[name], name
        else:
            assert value == pytest.approx(defaults[name], rel=1e-15), name


@pytest.mark.parametrize('node_name, module, cls, filename', NODES)
def test_yaml_file_starts_the_node(executor, ros_context, node_name, module, cls, filename):
    node_class = getattr(importlib.import_module(module), cls)
    node = node_class(context=ros_context,
                      cli_args=['--ros-args', '--params-file', str(CONFIG_DIR / filename)])
    executor.add_node(node)
    assert node.get_name() == node_name
    for spec in importlib.import_module(module).PARAMETER_SPECS:
        value = node.get_parameter(spec.name).value
        if isinstance(spec.default, (str, bool)):
            assert value == spec.default, spec.name
        else:
            value = list(value) if isinstance(spec.default, list) else value
            assert value == pytest.approx(spec.default), spec.name
    descriptor = node.describe_parameters([spec.name for spec in
                                           importlib.import_module(module).PARAMETER_SPECS])
    assert all(d.description for d in descriptor), 'every parameter has a description'


@pytest.mark.parametrize('executable, name, value', [
    ('sim_node', 'step_size', '-1.0'), ('estimator_node', 'theta', '-2.0'),
    ('sim_node', 'disturbance.torque', '[1e308, 0.0]'),
    ('controller_node', 'r', '0.0')])
def test_bad_parameter_stops_the_executable_with_a_clear_message(domain_id, executable, name,
                                                                 value):
    import os
    import subprocess
    import sys
    from pathlib import Path

    script = Path(sys.executable).parent / executable
    result = subprocess.run([str(script), '--ros-args', '-p', f'{name}:={value}'],
                            capture_output=True, text=True, timeout=60, env=dict(os.environ))
    assert result.returncode == 2, result.stdout + result.stderr
    assert f'{executable}: bad parameter' in result.stderr and name in result.stderr


@pytest.mark.parametrize('executable', ['sim_node', 'estimator_node', 'controller_node'])
@pytest.mark.parametrize('stop_signal', ['SIGINT', 'SIGTERM'])
def test_executable_stops_cleanly_on_a_signal(domain_id, executable, stop_signal):
    """A signal while the node is busy (sim and controller run 1 kHz timers) ends it with code 0
    and no traceback."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    script = Path(sys.executable).parent / executable
    process = subprocess.Popen([str(script)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, env=dict(os.environ))
    # Its start-up log line: the node is constructed and spinning (no fixed sleep, which a loaded
    # machine can outlast while the process still imports, before the handlers are installed).
    first_line = process.stdout.readline()
    assert '[INFO]' in first_line, first_line
    time.sleep(0.5)   # busy for a while (not a timing assumption: any moment must work)
    process.send_signal(getattr(signal, stop_signal))
    output, _ = process.communicate(timeout=20)
    assert process.returncode == 0, output
    assert 'Traceback' not in output, output
