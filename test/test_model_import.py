"""The model package is ROS-free: it imports with rclpy made unimportable."""

import subprocess
import sys

_SCRIPT = r'''
import sys
for name in ('rclpy', 'rosidl_runtime_py', 'rclpy.node'):
    sys.modules[name] = None  # any "import rclpy" now raises ImportError
import brachiation_model
import brachiation_model.dynamics, brachiation_model.integration
import brachiation_model.params, brachiation_model.errors
p = brachiation_model.RobotParams()
brachiation_model.linearize([1.0, 0, 0, 0, 0.5, 0], [0.0, 0.0], p)
ros = sorted(m for m in sys.modules if m.startswith(('rcl', 'rosidl', 'rmw')) and sys.modules[m])
assert not ros, ros
print('ok')
'''


def test_imports_without_rclpy():
    proc = subprocess.run([sys.executable, '-c', _SCRIPT], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, f'import failed without rclpy:\n{proc.stderr}'
    assert proc.stdout.strip() == 'ok'


def test_public_api_names():
    import brachiation_model as bm
    expected = {
        'RobotParams', 'ModelError', 'ModelParameterError', 'ModelInputError',
        'STATE_DIM', 'INPUT_DIM', 'JOINT_NAMES', 'ANGLE_INDICES', 'RATE_INDICES',
        'mass_matrix', 'coriolis', 'gravity', 'friction', 'f_g', 'x_dot', 'linearize',
        'equilibrium_torque', 'passive_joint_residual', 'is_passive_equilibrium', 'energy',
        'rk4_step', 'integrate', 'validate_state', 'validate_input'}
    missing = expected - set(bm.__all__)
    assert not missing, missing
    for name in bm.__all__:
        assert hasattr(bm, name), name
    assert (bm.STATE_DIM, bm.INPUT_DIM) == (6, 2)
    assert bm.JOINT_NAMES == ('joint1', 'joint2', 'joint3')
    assert bm.ANGLE_INDICES == (0, 2, 4) and bm.RATE_INDICES == (1, 3, 5)
    assert issubclass(bm.ModelParameterError, bm.ModelError)
    assert issubclass(bm.ModelParameterError, ValueError)
    assert issubclass(bm.ModelInputError, bm.ModelError)
    assert issubclass(bm.ModelInputError, ValueError)
