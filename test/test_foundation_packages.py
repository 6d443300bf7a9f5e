"""Every package imports; the ROS-free cores import with rclpy made unimportable."""
import importlib
import subprocess
import sys

import pytest

ALL_MODULES = ['brachiation_model', 'brachiation_common', 'brachiation_sim',
               'brachiation_estimator', 'brachiation_control', 'brachiation_experiments',
               'brachiation_msgs.msg', 'brachiation_sim.sim_node',
               'brachiation_estimator.estimator_node', 'brachiation_control.controller_node',
               'brachiation_experiments.run', 'brachiation_experiments.graph',
               'brachiation_experiments.scenario_parameters', 'brachiation_experiments.recorder',
               'brachiation_experiments.reproduce', 'brachiation_experiments.setpoint_player',
               'brachiation_benchmark.cli', 'brachiation_planner']

# The numerics: they must never need ROS (so they can be tested, benchmarked and reused alone).
ROS_FREE_MODULES = ['brachiation_model', 'brachiation_sim.simulator', 'brachiation_sim.sim_config',
                    'brachiation_sim.contact', 'brachiation_sim.sensor', 'brachiation_estimator',
                    'brachiation_estimator.hinf_filter', 'brachiation_estimator.hinf_recursion',
                    'brachiation_control',
                    'brachiation_control.lyapunov', 'brachiation_control.hinf_are',
                    'brachiation_control.hinf_are_solvers', 'brachiation_control.riccati_types',
                    'brachiation_control.riccati_solver', 'brachiation_control.controller_config',
                    'brachiation_control.controller_base', 'brachiation_control.hinf_controller',
                    'brachiation_control.baselines',
                    'brachiation_control.setpoint_queue', 'brachiation_control.controller_factory',
                    'brachiation_estimator.estimator', 'brachiation_model.paper',
                    'brachiation_model.declaration', 'brachiation_common.topics',
                    'brachiation_experiments.analysis',
                    'brachiation_experiments.scenario', 'brachiation_estimator.finite_difference',
                    'brachiation_benchmark.spec', 'brachiation_model.hybrid',
                    'brachiation_planner.collocation', 'brachiation_planner.quasi_static',
                    'brachiation_planner.state_machine', 'brachiation_experiments.traverse']


@pytest.mark.parametrize('module', ALL_MODULES)
def test_package_imports(module):
    importlib.import_module(module)


@pytest.mark.parametrize('module', ROS_FREE_MODULES)
def test_core_imports_without_rclpy(module):
    code = (
        "import sys\n"
        "for name in ('rclpy', 'rosidl_runtime_py', 'std_msgs', 'sensor_msgs', 'brachiation_msgs'):\n"
        "    sys.modules[name] = None  # makes `import name` raise ImportError\n"
        f"import {module}\n"
        "loaded = sorted(m for m in sys.modules if m.startswith('rcl') and sys.modules[m])\n"
        "assert not loaded, loaded\n")
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize('executable', ['sim_node', 'estimator_node', 'controller_node',
                                        'setpoint_player', 'brachiation-run',
                                        'brachiation-record', 'brachiation-analyze',
                                        'brachiation-reproduce', 'brachiation-benchmark',
                                        'planner_node', 'state_machine_node'])
def test_node_executables_in_venv(executable):
    from pathlib import Path

    script = Path(sys.executable).parent / executable
    assert script.is_file(), f'{script} missing: the console script was not installed'
