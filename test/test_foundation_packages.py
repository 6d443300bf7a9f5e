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
                    'brachiation_planner.state_machine', 'brachiation_experiments.traverse',
                    # the loop policies, the settings, the offline loop and what runs on it
                    'brachiation_common.parameter_specs', 'brachiation_control.controller_loop',
                    'brachiation_control.controller_settings', 'brachiation_sim.sim_loop',
                    'brachiation_sim.sim_settings', 'brachiation_estimator.estimator_settings',
                    'brachiation_experiments.scenario_parameters',
                    'brachiation_experiments.offline_loop', 'brachiation_experiments.fault_study',
                    'brachiation_experiments.estimation_study', 'brachiation_benchmark.execute',
                    'brachiation_benchmark.evaluate']

_NO_ROS = ("import sys\n"
           "for name in ('rclpy', 'rosidl_runtime_py', 'rcl_interfaces', 'builtin_interfaces', "
           "'std_msgs', 'sensor_msgs', 'brachiation_msgs'):\n"
           "    sys.modules[name] = None  # makes `import name` raise ImportError\n")


@pytest.mark.parametrize('module', ALL_MODULES)
def test_package_imports(module):
    importlib.import_module(module)


# A child interpreter with ROS unimportable and the third-party numerics loaded once; for each
# module name read on stdin it forks, the fork imports that module (none of our modules is loaded
# before it: each is imported as in a fresh interpreter, with everything it imports) and reports
# the error or the rcl* modules it loaded, as one JSON line. The same check as a `python -c` per
# module, without paying the interpreter and numpy/scipy start-up (about 1 s of CPU) 46 times.
_IMPORT_SERVER = _NO_ROS + """
import json, os, traceback
import numpy, scipy.linalg, scipy.optimize, scipy.sparse, yaml
assert not [m for m in sys.modules if m.startswith('brachiation') and sys.modules[m]]
for line in sys.stdin:
    module = line.strip()
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(read)
        try:
            __import__(module)
            loaded = sorted(m for m in sys.modules if m.startswith('rcl') and sys.modules[m])
            error = f'{module} loaded {loaded}' if loaded else ''
        except BaseException:
            error = traceback.format_exc()
        os.write(write, error.encode())
        os._exit(0)
    os.close(write)
    with os.fdopen(read, 'rb') as pipe:
        error = pipe.read().decode()
    _, status = os.waitpid(pid, 0)
    if status != 0:
        error += f'(the import of {module} ended the process: wait status {status})'
    print(json.dumps({'module': module, 'error': error}), flush=True)
"""


@pytest.fixture(scope='module')
def import_server():
    """``check(module) -> error text ('' when it imports without ROS)``, see _IMPORT_SERVER."""
    import json

    server = subprocess.Popen([sys.executable, '-c', _IMPORT_SERVER], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)

    def check(module: str) -> str:
        server.stdin.write(module + '\n')
        server.stdin.flush()
        line = server.stdout.readline()
        assert line, f'the import server exited (code {server.poll()})'
        answer = json.loads(line)
        assert answer['module'] == module
        return answer['error']

    yield check
    server.stdin.close()
    assert server.wait(timeout=60) == 0


@pytest.mark.parametrize('module', ROS_FREE_MODULES)
def test_core_imports_without_rclpy(module, import_server):
    error = import_server(module)
    assert not error, error


_RUNS = {
    'offline_loop': (
        "from brachiation_experiments.offline_loop import run_offline\n"
        "from brachiation_experiments.scenario import validate_scenario\n"
        "run = run_offline(validate_scenario({'name': 'no_ros', 'duration': 0.05,\n"
        "    'setpoints': [{'t': 0.0, 'theta': [0.6, 1.2, 0.97]}]})).run\n"
        "assert len(run.t) == 51\n"),
    'benchmark_worker': (
        "from brachiation_benchmark.evaluate import run_case\n"
        "from brachiation_benchmark.spec import Case\n"
        "result = run_case(Case('control_rate', 'control_rate', 50.0, 0, 'rest', 'ours', 'hinf',\n"
        "                       duration=0.2).as_dict())\n"
        "assert 'wall_s' in result\n"),
    'traverse_loop': (
        "from brachiation_experiments.traverse import TraverseConfig, traverse_configs\n"
        "from brachiation_model.ladder import ladder_bars\n"
        "from brachiation_experiments.offline_loop import OfflineLoop\n"
        "loop = OfflineLoop(None, configs=traverse_configs(TraverseConfig(swings=1), "
        "ladder_bars(1)))\n"
        "for _ in range(5):\n"
        "    loop.tick()\n"),
}


@pytest.mark.parametrize('what', sorted(_RUNS))
def test_offline_loop_benchmark_and_traverse_run_without_ros(what):
    """Not only imports: the offline loop, a benchmark worker's case and the traverse's loop run
    with every ROS module unimportable (the Dask workers and the studies never load ROS)."""
    code = _NO_ROS + _RUNS[what] + (
        "loaded = sorted(m for m in sys.modules if m.startswith(('rcl', 'rosidl', 'rmw'))\n"
        "                and sys.modules[m])\n"
        "assert not loaded, loaded\n")
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            timeout=300)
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
