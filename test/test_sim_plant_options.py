"""The simulator's plant options (ROS-free): torque noise, actuator response, measurement delay,
torque pulses, length / friction / torque-limit scales, and the scenario keys that set them."""
import math

import numpy as np
import pytest

from brachiation_model import ModelParameterError, RobotParams, rk4_step
from brachiation_sim.sim_config import SimConfig, SimConfigError
from brachiation_sim.simulator import Simulator

X0 = (1.2, 0.0, 0.3, 0.0, 0.1, 0.0)
TS = 0.002


def test_default_options_leave_the_plant_bit_identical():
    sim = Simulator(SimConfig(initial_state=X0, step_size=TS, angle_noise_sigma=1e-3, seed=4))
    rng = np.random.default_rng(4)
    x = np.array(X0)
    for _ in range(5):
        np.testing.assert_array_equal(sim.measure(), x[0::2] + rng.normal(0.0, 1e-3, 3))
        sim.set_command([3.0, -2.0])
        x = rk4_step(x, np.array([3.0, -2.0]), TS, RobotParams())
        np.testing.assert_array_equal(sim.step(), x)


def test_torque_noise_is_drawn_each_step_from_its_own_seeded_stream():
    sigma = 5.0
    sim = Simulator(SimConfig(initial_state=X0, step_size=TS, torque_noise_sigma=sigma,
                              angle_noise_sigma=1e-3, seed=7))
    torque_rng, angle_rng = np.random.default_rng((7, 1)), np.random.default_rng(7)
    x = np.array(X0)
    for _ in range(4):
        # the angle-noise draws are those of the same seed without torque noise
        np.testing.assert_array_equal(sim.measure(), x[0::2] + angle_rng.normal(0.0, 1e-3, 3))
        sim.set_command([1.0, 2.0])
        x = rk4_step(x, np.array([1.0, 2.0]) + torque_rng.normal(0.0, sigma, 2), TS,
                     RobotParams())
        np.testing.assert_array_equal(sim.step(), x)
    np.testing.assert_array_equal(sim.applied_torque, [1.0, 2.0])   # the actuator's, no noise


def test_first_order_lag_reaches_63_percent_after_one_time_constant():
    tau = 0.02
    config = SimConfig(initial_state=X0, step_size=TS, actuator_time_constant=tau)
    assert config.actuator_gain == pytest.approx(1.0 - math.exp(-TS / tau), rel=1e-15)
    sim = Simulator(config)
    sim.set_command([10.0, -20.0])
    np.testing.assert_array_equal(sim.applied_torque, [0.0, 0.0])    # nothing before a step
    for _ in range(int(round(tau / TS))):
        sim.step()
    np.testing.assert_allclose(sim.applied_torque, np.array([10.0, -20.0]) * (1 - math.exp(-1)),
                               rtol=1e-12)


def test_response_gain_two_overshoots_and_is_clipped_to_the_limits():
    sim = Simulator(SimConfig(initial_state=X0, step_size=TS, actuator_response_gain=2.0,
                              model=RobotParams(torque_limits=(15.0, 300.0))))
    sim.set_command([10.0, 10.0])
    seen = []
    for _ in range(3):
        sim.step()
        seen.append(sim.applied_torque.tolist())
    # u1 = 0 + 2 (10 - 0) = 20 -> 15 on joint 1 (clipped); joint 2: 20, 0, 20
    assert seen == [[15.0, 20.0], [5.0, 0.0], [15.0, 20.0]]


@pytest.mark.parametrize('delay_steps', [3.0, 2.5])
def test_measurement_delay_returns_the_angles_of_t_minus_delay(delay_steps):
    sim = Simulator(SimConfig(initial_state=X0, step_size=TS, measurement_delay=delay_steps * TS))
    angles = [np.array(X0)[0::2]]
    for k in range(8):
        measured = sim.measure()
        back = k - delay_steps
        if back <= 0:
            expected = angles[0]
        else:
            low = int(math.floor(back))
            expected = angles[low] + (back - low) * (angles[min(low + 1, k)] - angles[low])
        np.testing.assert_allclose(measured, expected, rtol=0, atol=1e-15)
        sim.set_command([40.0, -30.0])
        angles.append(sim.step()[0::2].copy())


def test_torque_pulses_are_gaussians_added_after_the_limits():
    pulses = [1.0, 0.01, 0.002, 30.0, 2.0, 0.02, 0.004, -50.0]
    sim = Simulator(SimConfig(initial_state=X0, step_size=TS, torque_pulses=pulses,
                              model=RobotParams(torque_limits=(1.0, 1.0))))
    np.testing.assert_allclose(sim.external_torque(0.01), [30.0, -50.0 * math.exp(-3.125)])
    np.testing.assert_allclose(sim.external_torque(0.012), [30.0 * math.exp(-0.5),
                                                            -50.0 * math.exp(-2.0)])
    assert sim.external_torque(1.0) is None
    sim.set_command([1.0, 1.0])
    sim.steps = 5                                      # t = 0.01: the first pulse's centre
    x = rk4_step(np.array(X0), np.array([1.0, 1.0]) + sim.external_torque(0.01), TS,
                 RobotParams(torque_limits=(1.0, 1.0)))
    np.testing.assert_array_equal(sim.step(), x)


@pytest.mark.parametrize('pulses, match', [([1.0, 0.0, 0.1], 'quadruples'),
                                           ([3.0, 0.0, 0.1, 1.0], 'joint'),
                                           ([1.0, 0.0, 0.0, 1.0], 'width'),
                                           ([1.0, math.nan, 0.1, 1.0], 'finite')])
def test_bad_pulses_are_refused(pulses, match):
    with pytest.raises(SimConfigError, match=match):
        SimConfig(torque_pulses=pulses)


@pytest.mark.parametrize('field, value', [('torque_noise_sigma', -1.0),
                                          ('actuator_time_constant', -0.01),
                                          ('actuator_response_gain', 0.0),
                                          ('actuator_response_gain', 2.5),
                                          ('measurement_delay', -0.001),
                                          ('length_scale', (1.0, 0.0, 1.0)),
                                          ('friction_scale', (1.0, 1.0)),
                                          ('torque_limit_scale', (1.0, -1.0))])
def test_bad_plant_options_name_the_field(field, value):
    with pytest.raises(SimConfigError, match=field):
        SimConfig(**{field: value})


def test_length_friction_and_limit_scales_of_the_model():
    p = RobotParams()
    assert p.scaled() == p
    q = p.scaled(length_scale=(1.2, 1.0, 0.8), friction_scale=(2.0, 1.0, 0.5),
                 torque_limit_scale=(0.5, 0.1), mass_scale=(1.5, 1.0, 1.0))
    assert (q.l1, q.l2, q.l3) == pytest.approx((1.2, 1.0, 0.4))
    # a uniform rod stays a uniform rod: I = m l^2 / 12 with the scaled mass and length
    assert q.I1 == pytest.approx(1.5 * 1.2 ** 2 / 12.0) and q.I3 == pytest.approx(0.5 * 0.16 / 12)
    assert (q.b1, q.b2, q.b3) == pytest.approx((0.2, 0.1, 0.05))
    assert q.torque_limits == pytest.approx((100.0, 30.0))
    with pytest.raises(ModelParameterError, match='l3 must be <= l1'):
        p.scaled(length_scale=(0.4, 1.0, 1.0))
    with pytest.raises(ModelParameterError, match='torque_limit_scale'):
        p.scaled(torque_limit_scale=(1.0, 1.0, 1.0))
    plant = SimConfig(length_scale=(1.2, 1.0, 0.8), torque_limit_scale=(0.5, 0.1)).plant
    assert plant.l1 == pytest.approx(1.2) and plant.torque_limits == pytest.approx((100.0, 30.0))


def test_scenario_keys_reach_the_simulator_configuration():
    from brachiation_experiments.offline_loop import loop_configs
    from brachiation_experiments.scenario import ScenarioError, validate_scenario

    raw = {'name': 'options', 'setpoints': [{'t': 0.0, 'theta': ['pi/4', 'pi/2', 'pi/4']}],
           'plant': {'length_scale': [1.1, 1.0, 1.0], 'friction_scale': [1.0, 2.0, 1.0],
                     'torque_limit_scale': [0.5, 0.5]},
           'noise': {'torque_sigma': 3.0, 'seed': 2},
           'actuator': {'time_constant': 0.01, 'response_gain': 0.9},
           'sensor': {'delay': 0.004},
           'pulses': [{'joint': 2, 't': 1.0, 'width': 0.05, 'amplitude': -20.0}]}
    scenario = validate_scenario(raw)
    assert scenario.with_changes() == scenario
    configs = loop_configs(scenario)
    sim = configs.sim
    assert sim.length_scale == (1.1, 1.0, 1.0) and sim.friction_scale == (1.0, 2.0, 1.0)
    assert sim.plant.torque_limits == (100.0, 150.0)
    assert configs.controller.torque_limits == (200.0, 300.0)      # the nodes keep the model
    assert (sim.torque_noise_sigma, sim.actuator_time_constant, sim.actuator_response_gain,
            sim.measurement_delay, sim.seed) == (3.0, 0.01, 0.9, 0.004, 2)
    assert sim.torque_pulses == ((1, 1.0, 0.05, -20.0),)
    for key, value in (('actuator', {'response_gain': 3.0}), ('sensor', {'lag': 1.0}),
                       ('pulses', [{'joint': 3, 't': 0.0, 'width': 0.1, 'amplitude': 1.0}]),
                       ('noise', {'torque_sigma': -1.0})):
        with pytest.raises(ScenarioError, match=key):
            validate_scenario({**raw, key: value})
