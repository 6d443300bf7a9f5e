"""`colcon build` of src/ into a temporary workspace puts every node where `ros2 run` looks."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO_ROOT

NODE_EXECUTABLES = {
    'brachiation_sim': ['sim_node'],
    'brachiation_estimator': ['estimator_node'],
    'brachiation_control': ['controller_node'],
    'brachiation_experiments': ['setpoint_player', 'brachiation-run', 'brachiation-record',
                                'brachiation-analyze', 'brachiation-reproduce'],
}
PACKAGES = ['brachiation_msgs', 'brachiation_model', 'brachiation_common', *NODE_EXECUTABLES]


@pytest.mark.slow
def test_colcon_build_installs_ros2_run_layout(tmp_path):
    venv = Path(sys.executable).parent.parent
    colcon = venv / 'bin' / 'colcon'
    assert colcon.is_file(), 'colcon-common-extensions is not installed in the venv'
    workspace = tmp_path / 'ws'
    shutil.copytree(REPO_ROOT / 'src', workspace / 'src', symlinks=False)
    shutil.copytree(REPO_ROOT / 'config', workspace / 'config')
    env = dict(os.environ, AMENT_PREFIX_PATH=str(venv), CMAKE_PREFIX_PATH=str(venv),
               PATH=f"{venv / 'bin'}:{os.environ['PATH']}", COLCON_HOME=str(tmp_path / 'colcon'))
    result = subprocess.run(
        [str(colcon), 'build', '--cmake-args', f'-DPython3_EXECUTABLE={sys.executable}',
         '-DBUILD_TESTING=OFF', '--event-handlers', 'console_direct-'],
        cwd=workspace, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    install = workspace / 'install'
    for package in PACKAGES:
        marker = install / package / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
        assert marker.is_file(), f'{package}: ament index marker missing'
    for package, executables in NODE_EXECUTABLES.items():
        for executable in executables:
            path = install / package / 'lib' / package / executable
            assert path.is_file() and os.access(path, os.X_OK), f'{path} missing (ros2 run)'
    generated = list((install / 'brachiation_msgs').rglob('_controller_status.py'))
    assert generated, 'brachiation_msgs Python bindings were not generated'
    for package, config in (('brachiation_sim', 'sim.yaml'),
                            ('brachiation_estimator', 'estimator.yaml'),
                            ('brachiation_control', 'controller.yaml'),
                            ('brachiation_experiments', 'scenarios/setpoint_1.yaml')):
        path = install / package / 'share' / package / 'config' / config
        assert path.is_file(), f'{path} missing: config files must install to share/<pkg>'
