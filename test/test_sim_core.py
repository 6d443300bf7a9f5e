"""The ROS-free Simulator: limits, held torque, disturbance window, noise seed, config errors."""
import math

import numpy as np
import pytest

from brachiation_model import RobotParams, rk4_step
from brachiation_sim.sim_config import SimConfig, SimConfigError
from brachiation_sim.simulator import CommandError, Simulator

X0 = (1.2, 0.0, 0.3, 0.0, 0.1, 0.0)


def test_disturbance_is_added_only_inside_its_window():
    sim = Simulator(SimConfig(initial_state=X0, step_size=0.001, disturbance_torque=(5.0, -3.0),
                              disturbance_start=0.002, disturbance_end=0.004))
    sim.set_command([1.0, 1.0])
    x, params = np.array(X0), RobotParams()
    for k in range(6):
        torque = np.array([6.0, -2.0]) if 2 <= k < 4 else np.array([1.0, 1.0])
        x = rk4_step(x, torque, 0.001, params)
        np.testing.assert_array_equal(sim.step(), x)


def test_noise_is_seeded_and_reset_restarts_it():
    sim = Simulator(SimConfig(initial_state=X0, angle_noise_sigma=1e-3, seed=3))
    first = [sim.measure() for _ in range(3)]
    sim.reset()
    again = [sim.measure() for _ in range(3)]
    np.testing.assert_array_equal(first, again)
    assert np.std(np.array(first) - np.array(X0)[0::2]) > 1e-5


def test_commands_are_clipped_and_bad_ones_rejected():
    sim = Simulator(SimConfig(model=RobotParams(torque_limits=(10.0, 20.0))))
    np.testing.assert_array_equal(sim.set_command([50.0, -50.0]), [10.0, -20.0])
    assert sim.saturated.tolist() == [True, True]
    for bad in ([1.0], [1.0, math.nan], [math.inf, 0.0]):
        with pytest.raises(CommandError):
            sim.set_command(bad)
    np.testing.assert_array_equal(sim.applied_torque, [10.0, -20.0])
    assert sim.rejected_commands == 3


@pytest.mark.parametrize('field, value', [('step_size', 0.0), ('substeps', 0),
                                          ('initial_state', (0.0,) * 5),
                                          ('mass_scale', (1.0, 0.0, 1.0)),
                                          ('command_timeout', -1.0),
                                          ('angle_noise_sigma', -0.1), ('time_mode', 'fast'),
                                          ('disturbance_torque', (1.0, math.nan))])
def test_bad_config_names_the_field(field, value):
    with pytest.raises(SimConfigError, match=field):
        SimConfig(**{field: value})


def test_a_step_that_would_give_a_non_finite_state_raises_and_keeps_the_state():
    from brachiation_sim.simulator import PlantDivergedError
    sim = Simulator(SimConfig(time_mode='lockstep'))
    sim.state = np.array([1e308, 1e308, 0.0, 0.0, 0.0, 0.0])
    before = sim.state.copy()
    with pytest.raises(PlantDivergedError, match='non-finite'):
        sim.step()
    np.testing.assert_array_equal(sim.state, before)
    assert sim.steps == 0
