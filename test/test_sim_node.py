"""sim_node over real DDS: angles only, matches the integrator, lockstep determinism, limits,
stale-command fallback and rejection of bad commands."""
import math

import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from brachiation_common import topics
from brachiation_common.parameters import NodeParameterError
from brachiation_common.qos import LOOP_QOS
from brachiation_model import RobotParams, integrate
from brachiation_model.sampling import SAMPLE_PERIOD
from brachiation_sim.sim_node import SimNode
from conftest import CONFIG_DIR, Peer, spin_until

DISPLACED = [1.2, 0.0, 0.3, 0.0, 0.1, 0.0]


def _driver(executor, context):
    """The test peer: publishes effort commands, records joint_states and ground truth."""
    driver = Peer(executor, context, 'sim_test_driver')
    driver.pub = driver.publisher(Float64MultiArray, topics.EFFORT_COMMANDS, LOOP_QOS)
    driver.measured = driver.record(JointState, topics.JOINT_STATES)
    driver.truth = driver.record(JointState, topics.GROUND_TRUTH)
    return driver


def connect(driver):
    assert driver.spin_until(lambda: driver.pub.get_subscription_count() > 0
                             and driver.measured and driver.truth), 'sim_node not discovered'


def command(driver, values):
    driver.pub.publish(Float64MultiArray(data=[float(v) for v in values]))


def lockstep(driver, steps, values=(0.0, 0.0)):
    """Send one command per received measurement, ``steps`` times; return the truth states."""
    start = len(driver.truth)
    for k in range(steps):
        command(driver, values)
        assert driver.spin_until(lambda: len(driver.truth) >= start + k + 1), \
            f'lockstep step {k} timed out'
    return driver.truth[start:start + steps]


def make_sim(executor, context, **overrides):
    """A sim_node at the tests' period, 1 ms (the paper's; the shipped default is 2 ms)."""
    overrides.setdefault('step_size', 0.001)
    params = [Parameter(name, value=value) for name, value in overrides.items()]
    node = SimNode(context=context, parameter_overrides=params)
    executor.add_node(node)
    return node


def test_joint_states_carry_angles_and_the_commanded_torque_no_rates(executor, ros_context):
    make_sim(executor, ros_context, time_mode='lockstep')
    driver = _driver(executor, ros_context)
    connect(driver)
    msg = driver.measured[-1]
    assert list(msg.name) == ['joint1', 'joint2', 'joint3']
    assert len(msg.position) == 3 and all(math.isfinite(p) for p in msg.position)
    assert len(msg.velocity) == 0, 'joint_states must not carry the rates'
    assert list(msg.effort) == [0.0, 0.0, 0.0], 'no command yet: zero torque'
    truth = driver.truth[-1]
    assert len(truth.velocity) == 3 and len(truth.effort) == 3
    lockstep(driver, 1, values=(250.0, -4.0))       # beyond |T1| <= 200: clipped
    assert list(driver.measured[-1].effort) == [200.0, -4.0, 0.0], \
        'the torque commanded over the step that ended at this sample, after the limits'


def test_free_fall_matches_pure_integrator(executor, ros_context):
    make_sim(executor, ros_context, time_mode='lockstep', initial_state=DISPLACED, substeps=2)
    driver = _driver(executor, ros_context)
    connect(driver)
    steps = 300
    states = lockstep(driver, steps)
    reference = integrate(np.array(DISPLACED), np.zeros(2), 0.001, steps, RobotParams(), substeps=2)
    got = np.array([[m.position[0], m.velocity[0], m.position[1], m.velocity[1],
                     m.position[2], m.velocity[2]] for m in states])
    np.testing.assert_allclose(got, reference[1:], rtol=0, atol=1e-12)
    assert abs(got[-1, 0] - DISPLACED[0]) > 0.01, 'the robot should have moved under gravity'
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in states]
    np.testing.assert_allclose(stamps, 0.001 * np.arange(1, steps + 1), atol=1e-9)


def _noisy_lockstep_run(executor, context):
    node = make_sim(executor, context, time_mode='lockstep', angle_noise_sigma=1e-3, seed=7)
    driver = _driver(executor, context)
    connect(driver)
    states = lockstep(driver, 50, values=(1.0, -2.0))
    # Keyed by stamp: the first measurement may be re-sent (lockstep_resend_period) any number of
    # times before the first command, depending on the machine's load; a re-send is identical.
    stamps = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in states]
    assert spin_until(executor, lambda: stamps[-1] in {
        (m.header.stamp.sec, m.header.stamp.nanosec) for m in driver.measured})
    by_stamp = {(m.header.stamp.sec, m.header.stamp.nanosec): tuple(m.position)
                for m in driver.measured}
    result = [by_stamp[stamp] for stamp in stamps]
    truth = [tuple(m.position) + tuple(m.velocity) for m in states]
    executor.remove_node(node)
    executor.remove_node(driver.node)
    node.destroy_node()
    driver.node.destroy_node()
    return result, truth


def test_lockstep_is_deterministic_run_to_run(executor, ros_context):
    first = _noisy_lockstep_run(executor, ros_context)
    second = _noisy_lockstep_run(executor, ros_context)
    assert first == second, 'two lockstep runs with the same seed differ'


def test_torque_limits_are_applied(executor, ros_context):
    make_sim(executor, ros_context, time_mode='lockstep', **{'model.torque_limits': [50.0, 80.0]})
    driver = _driver(executor, ros_context)
    connect(driver)
    state = lockstep(driver, 1, values=(500.0, -500.0))[0]
    assert list(state.effort) == [50.0, -80.0, 0.0]
    state = lockstep(driver, 1, values=(10.0, -20.0))[0]
    assert list(state.effort) == [10.0, -20.0, 0.0]


@pytest.mark.parametrize('damping', [(0.0, 0.0), (20.0, 30.0)])
def test_stale_command_falls_back_to_the_damping_only_torque(executor, ros_context, damping):
    """After command_timeout the actuators apply T_i = -c_i dth_i, computed each step from the
    rates at its start (the previous sample's), so c = 0 is zero torque."""
    node = make_sim(executor, ros_context, time_mode='realtime', command_timeout=0.05,
                    stale_damping=list(damping))
    driver = _driver(executor, ros_context)
    connect(driver)
    assert node.command_stale, 'no command yet: the plant must run on the fallback'

    def applied() -> bool:   # re-sent until applied: one late step must not make it stale
        command(driver, (5.0, 6.0))
        return list(driver.truth[-1].effort) == [5.0, 6.0, 0.0]
    assert spin_until(executor, applied), 'command not applied'
    assert spin_until(executor, lambda: node.command_stale, timeout=2.0), 'staleness not detected'
    start = len(driver.truth)

    def consecutive_pair():
        for before, after in zip(driver.truth[start:], driver.truth[start + 1:]):
            gap = (after.header.stamp.sec - before.header.stamp.sec) * 1_000_000_000 + \
                (after.header.stamp.nanosec - before.header.stamp.nanosec)   # int: exact
            if abs(gap - 1_000_000) < 1000:   # one 1 ms step apart (float stamps: ±256 ns)
                return before, after
        return None
    assert spin_until(executor, lambda: consecutive_pair() is not None, timeout=5.0)
    before, after = consecutive_pair()
    expected = [-damping[i] * before.velocity[i] for i in range(2)]
    assert list(after.effort[:2]) == pytest.approx(expected, rel=1e-12, abs=1e-12)
    if damping[0] > 0.0:
        assert any(abs(v) > 1e-6 for v in expected), 'the robot should be moving'


@pytest.mark.parametrize('bad', [[1.0], [1.0, 2.0, 3.0], [math.nan, 1.0], [1.0, math.inf], [],
                                 [1e308, 0.0], [0.0, -1001.0]])
def test_bad_commands_are_rejected_and_keep_the_torque(executor, ros_context, bad):
    node = make_sim(executor, ros_context, time_mode='lockstep')
    driver = _driver(executor, ros_context)
    connect(driver)
    lockstep(driver, 1, values=(3.0, 4.0))
    count = len(driver.truth)
    command(driver, bad)
    assert spin_until(executor, lambda: node.sim.rejected_commands == 1), 'bad command not seen'
    executor.spin_once(timeout_sec=0.05)
    assert len(driver.truth) == count, 'a rejected command must not advance the lockstep plant'
    assert node.sim.applied_torque.tolist() == [3.0, 4.0]
    state = lockstep(driver, 1, values=(3.0, 4.0))[0]
    assert list(state.effort) == [3.0, 4.0, 0.0]


def test_yaml_file_starts_the_node(executor, ros_context):
    node = SimNode(context=ros_context,
                   cli_args=['--ros-args', '--params-file', str(CONFIG_DIR / 'sim.yaml')])
    executor.add_node(node)
    assert node.config.step_size == SAMPLE_PERIOD.default and node.config.plant.torque_limits == (200.0, 300.0)


@pytest.mark.parametrize('name, value', [('step_size', -1.0), ('substeps', 0),
                                         ('initial_state', [0.0] * 5), ('model.m1', -1.0),
                                         ('time_mode', 'sometimes'), ('model.torque_limits', [1.0, 0.0]),
                                         ('plant.mass_scale', [1.0, 0.0, 1.0]),
                                         ('disturbance.torque', [1e308, 0.0]),
                                         ('initial_state', [1e5, 0.0, 0.0, 0.0, 0.0, 0.0]),
                                         ('disturbance.end', -1.0), ('max_command', 100.0)])
def test_bad_parameters_stop_start_up(ros_context, name, value):
    with pytest.raises(NodeParameterError, match=name.split('.')[-1]):
        SimNode(context=ros_context, parameter_overrides=[Parameter(name, value=value)])


def test_autostart_false_waits_for_start_service_and_stops_at_end_time(executor, ros_context):
    from std_srvs.srv import Trigger

    node = make_sim(executor, ros_context, time_mode='lockstep', autostart=False, end_time=0.005)
    driver = _driver(executor, ros_context)
    assert spin_until(executor, lambda: driver.pub.get_subscription_count() > 0)
    executor.spin_once(timeout_sec=0.3)
    assert not driver.measured, 'nothing may be published before ~/start'
    client = driver.node.create_client(Trigger, '/sim_node/start')
    assert client.wait_for_service(timeout_sec=5.0)
    future = client.call_async(Trigger.Request())
    executor.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.result().success
    assert spin_until(executor, lambda: driver.truth), 'no measurement after ~/start'
    lockstep(driver, 5)
    command(driver, (0.0, 0.0))
    executor.spin_once(timeout_sec=0.1)
    assert node.sim.steps == 5 and not node.running, 'must stop at end_time = 5 steps'
    assert len(driver.truth) == 6


def test_reset_service_restores_the_initial_state(executor, ros_context):
    from std_srvs.srv import Trigger

    node = make_sim(executor, ros_context, time_mode='lockstep', initial_state=DISPLACED)
    driver = _driver(executor, ros_context)
    connect(driver)
    lockstep(driver, 20)
    assert node.sim.time > 0
    client = driver.node.create_client(Trigger, '/sim_node/reset')
    assert client.wait_for_service(timeout_sec=5.0)
    future = client.call_async(Trigger.Request())
    executor.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.result().success and node.sim.time == 0.0
    assert node.sim.state.tolist() == DISPLACED


def test_held_robot_publishes_fresh_stamps_until_commanded(executor, ros_context):
    """On its stand (real time, before the first command) the state is held but every
    measurement carries a new stamp, so the estimator takes each one and a controller that
    connects late still gets estimates (and then commands, which release the robot)."""
    make_sim(executor, ros_context, time_mode='realtime')
    driver = _driver(executor, ros_context)
    connect(driver)
    assert spin_until(executor, lambda: len(driver.measured) >= 5), "no measurements"
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in driver.measured]
    assert all(b > a for a, b in zip(stamps, stamps[1:])), stamps
    assert len({tuple(m.position) for m in driver.truth}) == 1, "the state is held"


def test_real_time_factor_is_measured_and_a_slow_simulation_warns(ros_context, monkeypatch):
    """Against a controllable clock: 0.5 s of simulated time in 1 s of wall time is x0.5."""
    node = SimNode(context=ros_context, parameter_overrides=[
        Parameter('time_mode', value='realtime'), Parameter('markers.enabled', value=False),
        Parameter('step_size', value=0.001)])
    wall = [100.0]
    monkeypatch.setattr(node, '_now_wall', lambda: wall[0])
    warnings = []
    monkeypatch.setattr(node.get_logger(), 'warning',
                        lambda text, **_: warnings.append(text))

    def second(steps):
        node.sim.steps += steps
        wall[0] += 1.0
        node._publish_diagnostics()

    node._publish_diagnostics()
    second(0)                       # held on its stand: no factor
    second(1000)                    # released mid-window: not a whole window of stepping
    assert math.isnan(node.real_time_factor) and not warnings
    second(1000)
    assert node.real_time_factor == pytest.approx(1.0) and not warnings
    second(500)
    assert node.real_time_factor == pytest.approx(0.5)
    assert warnings and '0.50 x real time' in warnings[-1]
    node.destroy_node()
