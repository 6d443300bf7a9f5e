"""The MPC baseline (controller_type: mpc): its CasADi model, its closed loop, its failures.

The model check is independent: the CasADi dynamics are derived by Lagrange's equations from the
kinematics (brachiation_control.mpc_model), the model's from hand-derived closed forms.
"""
import math

import numpy as np
import pytest

from brachiation_control import ControllerConfig, make_controller
from brachiation_control.controller_config import ControllerConfigError
from brachiation_control.mpc_controller import MpcController
from brachiation_control.mpc_model import drift_and_input, rk4_map
from brachiation_control.riccati_types import RiccatiStatus
from brachiation_experiments.analysis import compute_metrics
from brachiation_experiments.offline_loop import run_offline
from brachiation_experiments.scenario import validate_scenario
from brachiation_model import RobotParams, f_g, paper, rk4_step
from conftest import spin_until

SETPOINT_1 = paper.paper_setpoint(5.0)
LIMITS = np.array([200.0, 300.0])


def _x(theta, rates=(0.0, 0.0, 0.0)):
    return np.array([theta[0], rates[0], theta[1], rates[1], theta[2], rates[2]], dtype=float)


@pytest.mark.parametrize('params', [RobotParams(), RobotParams(m1=1.7, l2=0.8, I3=0.02, b2=0.4,
                                                               g=9.7)])
def test_casadi_dynamics_equal_the_model_on_random_states(params):
    casadi_f_g = drift_and_input(params)
    rng = np.random.default_rng(20)
    for _ in range(200):
        x = rng.uniform(-math.pi, math.pi, 6) * np.array([1.0, 3.0, 1.0, 3.0, 1.0, 3.0])
        f_model, g_model = f_g(x, params)
        f_casadi, g_casadi = casadi_f_g(x)
        np.testing.assert_allclose(np.asarray(f_casadi).ravel(), f_model, rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(np.asarray(g_casadi), g_model, rtol=1e-12, atol=1e-12)


def test_casadi_rk4_step_equals_the_plants():
    params = RobotParams()
    step = rk4_map(params, 0.025)
    rng = np.random.default_rng(21)
    for _ in range(20):
        x, u = rng.uniform(-2.0, 2.0, 6), rng.uniform(-100.0, 100.0, 2)
        np.testing.assert_allclose(np.asarray(step(x, u)).ravel(),
                                   rk4_step(x, u, 0.025, params), rtol=1e-12, atol=1e-12)


def test_mpc_is_registered_and_refuses_other_robots():
    ctrl = make_controller(ControllerConfig(controller_type='mpc'))
    assert isinstance(ctrl, MpcController)
    with pytest.raises(ControllerConfigError, match='model'):
        MpcController(ControllerConfig(controller_type='mpc', model=RobotParams(robot='two_link')))


@pytest.mark.slow
def test_mpc_holds_setpoint_1_in_the_offline_loop_from_a_small_offset():
    start = _x(np.add(SETPOINT_1, [0.05, -0.05, 0.05]))
    raw = {'name': 'mpc_hold', 'duration': 4.0, 'initial_state': start.tolist(),
           'setpoints': [{'t': 0.0, 'theta': list(SETPOINT_1)}],
           'controller': {'controller_type': 'mpc'}}
    result = run_offline(validate_scenario(raw))
    run = result.run
    metrics = compute_metrics(run, steady_window=1.0)
    assert all(o.riccati_ok for o in result.outputs), 'every MPC solve succeeded'
    assert np.all(np.isfinite(run.u)) and np.all(np.abs(run.u) <= LIMITS)
    last = run.t >= run.t[-1] - 1.0
    error = np.abs(run.x[last][:, 0::2] - np.asarray(SETPOINT_1))
    assert error.max() < 1e-2, f'the pose held within 0.01 rad over the last second: {error.max()}'
    assert max(metrics['rmse_steady'][0::2]) < 5e-3, metrics['rmse_steady']


def test_failed_solve_falls_back_to_lqr_and_is_reported_then_recovers():
    ctrl = MpcController(ControllerConfig(controller_type='mpc'))
    ctrl.set_setpoint(SETPOINT_1)
    # rates of 1e200 rad/s: finite for the input check, but the prediction overflows
    wild = _x(SETPOINT_1, (1e200, 0.0, 0.0))
    out = ctrl.compute(wild, 0.0)
    assert not out.riccati_ok and out.riccati_reused and out.failures == 1
    assert out.status is RiccatiStatus.SOLVER_FAILED and 'LQR fallback' in out.message
    assert np.all(np.isfinite(out.u)) and np.all(np.abs(out.u) <= LIMITS)
    assert np.allclose(np.abs(out.u), LIMITS), 'the LQR law on that error saturates'
    near = _x(np.add(SETPOINT_1, 0.01))
    out = ctrl.compute(near, 0.002)
    assert out.riccati_ok and out.failures == 1 and out.message == ''
    assert np.all(np.isfinite(out.u))


def test_a_solve_over_its_time_bound_is_a_reported_failure():
    """No solve takes 1 ns: every tick is late, falls back to the LQR law and says so."""
    ctrl = MpcController(ControllerConfig(controller_type='mpc', mpc_max_solve_time=1e-9))
    ctrl.set_setpoint(SETPOINT_1)
    x = _x([math.pi / 2, 0.0, 0.0])
    out = ctrl.compute(x, 0.0)
    assert not out.riccati_ok and out.failures == 1 and 'MPC solve late' in out.message
    assert out.status is RiccatiStatus.NOT_CONVERGED
    assert np.all(np.isfinite(out.u)) and np.all(np.abs(out.u) <= LIMITS)
    # the fallback is the LQR law at the setpoint (the MPC shapes no approach)
    lqr = make_controller(ControllerConfig(controller_type='lqr', approach_shaping=False))
    lqr.set_setpoint(SETPOINT_1)
    np.testing.assert_allclose(out.u, lqr.compute(x).u, rtol=1e-12, atol=1e-9)
    unbounded = MpcController(ControllerConfig(controller_type='mpc'))
    unbounded.set_setpoint(SETPOINT_1)
    assert unbounded.compute(_x([math.pi / 2, 0.0, 0.0]), 0.0).riccati_ok


def test_bad_estimate_gives_zero_torque_not_a_solve():
    ctrl = MpcController(ControllerConfig(controller_type='mpc'))
    ctrl.set_setpoint(SETPOINT_1)
    out = ctrl.compute([math.nan] * 6)
    assert out.status is RiccatiStatus.INVALID_INPUT and list(out.u) == [0.0, 0.0]


def test_controller_node_with_mpc_commands_finite_torques_over_dds(executor, ros_context):
    """Lockstep (a command per estimate): the node runs the MPC and publishes its commands."""
    from brachiation_msgs.msg import ControllerStatus
    from test_node_controller import _lockstep, publish_estimate, publish_setpoint

    node, peer = _lockstep(executor, ros_context, controller_type='mpc')
    publish_setpoint(peer, SETPOINT_1)
    executor.spin_once(timeout_sec=0.1)
    params, x = RobotParams(), _x(np.add(SETPOINT_1, [0.03, -0.02, 0.01]))
    for k in range(1, 6):
        publish_estimate(peer, 0.002 * k, x[0::2], x[1::2])
        assert spin_until(executor, lambda: len(peer.commands) == k
                          and len(peer.statuses) == k), f'no command {k}'
        x = rk4_step(x, np.array(peer.commands[-1].data), 0.002, params)
    status = peer.statuses[-1]
    assert status.controller_type == 'mpc'
    assert status.mode == ControllerStatus.MODE_ACTIVE and status.riccati_ok, status.message
    assert status.riccati_failures == 0 and status.solve_time_us > 0
    commands = np.array([c.data for c in peer.commands])
    assert commands.shape == (5, 2) and np.all(np.isfinite(commands))
    assert np.all(np.abs(commands) <= LIMITS) and np.any(commands != 0.0)
    np.testing.assert_allclose(status.effort, commands[-1])


def test_a_benchmark_run_of_the_mpc_imports_no_rclpy():
    """What a Dask worker does with an mpc pair: run_case in a fresh process, without ROS."""
    import json
    import subprocess
    import sys

    code = ('import json, sys\n'
            'from brachiation_benchmark.evaluate import run_case\n'
            'from brachiation_benchmark.spec import Case\n'
            "case = Case('model', 'm1', 1.2, 0, 'offset', 'mpc', 'hinf', duration=0.4)\n"
            'result = run_case(case.as_dict())\n'
            "print(json.dumps({'rclpy': 'rclpy' in sys.modules, 'error': result.get('error'),\n"
            "                  'diverged': 'diverged' in result['reasons']}))\n")
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120, check=True)
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report == {'rclpy': False, 'error': None, 'diverged': False}, report


def test_the_compiled_linearisation_serves_any_parameters_and_matches_the_model():
    """One Function for every parameter set (the hand-over's swapped model, a plant variant):
    its step equals the plant's RK4 step of those parameters, its Jacobian finite differences."""
    from brachiation_control.mpc_codegen import compiled
    from brachiation_control.mpc_model import linearised_step, parameter_vector

    step = compiled(linearised_step(0.025))
    rng = np.random.default_rng(22)
    for params in (RobotParams(), RobotParams(m2=1.4, l1=1.2, b3=0.3)):
        x, u = rng.uniform(-1.0, 1.0, 6), rng.uniform(-50.0, 50.0, 2)
        x_next, A, B = (np.asarray(v) for v in step(x, u, parameter_vector(params)))
        np.testing.assert_allclose(x_next.ravel(), rk4_step(x, u, 0.025, params), rtol=1e-12,
                                   atol=1e-12)
        h = 1e-6
        for j in range(6):
            dx = np.zeros(6)
            dx[j] = h
            column = (rk4_step(x + dx, u, 0.025, params) - rk4_step(x - dx, u, 0.025, params))
            np.testing.assert_allclose(A[:, j], column / (2 * h), rtol=1e-6, atol=1e-7)
        for j in range(2):
            du = np.zeros(2)
            du[j] = h
            column = (rk4_step(x, u + du, 0.025, params) - rk4_step(x, u - du, 0.025, params))
            np.testing.assert_allclose(B[:, j], column / (2 * h), rtol=1e-6, atol=1e-7)
