"""The simulator's faults (``fault.*``) and its stale-command fallback, on the core (no ROS).

Each fault acts over ``[start, start + duration)`` of simulated time and nowhere else; the
stale-command torque is the documented damping law ``T_i = -c_i dth_i``, clipped.
"""
import numpy as np
import pytest

from brachiation_sim.sim_config import SimConfig, SimConfigError, in_window
from brachiation_sim.simulator import Simulator

TS = 0.001


def _measurements(sim: Simulator, steps: int) -> list:
    samples = []
    for _ in range(steps):
        samples.append(sim.measure())
        sim.set_command((10.0, 10.0))
        sim.step()
    return samples


def test_window_is_half_open_and_zero_duration_is_off():
    assert in_window((1.0, 0.5), 1.0) and in_window((1.0, 0.5), 1.499)
    assert not in_window((1.0, 0.5), 1.5) and not in_window((1.0, 0.5), 0.999)
    assert not in_window((0.0, 0.0), 0.0)


def test_dropout_gives_no_measurement_inside_its_window_only():
    samples = _measurements(Simulator(SimConfig(step_size=TS, dropout=(0.010, 0.005))), 30)
    missing = [k for k, y in enumerate(samples) if y is None]
    assert missing == [10, 11, 12, 13, 14]


def test_stuck_sensor_repeats_the_first_sample_of_the_window_then_moves_again():
    sim = Simulator(SimConfig(step_size=TS, stuck_sensor=(0.010, 0.005), angle_noise_sigma=1e-3))
    samples = _measurements(sim, 30)
    for k in range(11, 15):
        np.testing.assert_array_equal(samples[k], samples[10])
    assert not np.array_equal(samples[15], samples[10])
    assert not np.array_equal(samples[9], samples[10])


def test_noise_spikes_hit_one_sample_per_period_with_alternating_sign():
    clean = _measurements(Simulator(SimConfig(step_size=TS)), 60)
    spiky = _measurements(Simulator(SimConfig(step_size=TS, noise_spikes=(0.010, 0.030, 0.010, 2.0))), 60)
    offsets = [float(np.mean(b - a)) for a, b in zip(clean, spiky)]
    hit = {k: round(v, 9) for k, v in enumerate(offsets) if abs(v) > 1e-12}
    assert hit == {10: 2.0, 20: -2.0, 30: 2.0}


def test_noise_spikes_need_a_positive_period():
    with pytest.raises(SimConfigError, match='period'):
        SimConfig(step_size=TS, noise_spikes=(1.0, 1.0, 0.0, 2.0))


def test_actuator_2_stuck_at_zero_torque_applies_no_torque_in_its_window():
    sim = Simulator(SimConfig(step_size=TS, actuator2_zero=(0.005, 0.003)))
    applied = []
    for _ in range(12):
        sim.set_command((10.0, 20.0))
        sim.step()
        applied.append(sim.applied_torque.tolist())
    assert [a for a in applied[5:8]] == [[10.0, 0.0]] * 3
    assert applied[4] == applied[8] == [10.0, 20.0]
    # and the plant moves as under T2 = 0: the same as a plant commanded [10, 0] over the window
    reference = Simulator(SimConfig(step_size=TS))
    for k in range(8):
        reference.set_command((10.0, 0.0 if k >= 5 else 20.0))
        reference.step()
    other = Simulator(SimConfig(step_size=TS, actuator2_zero=(0.005, 0.003)))
    for _ in range(8):
        other.set_command((10.0, 20.0))
        other.step()
    np.testing.assert_array_equal(other.state, reference.state)


def test_stale_command_torque_is_damping_only_and_clipped():
    x0 = (0.5, 3.0, 1.0, -2.0, 0.2, 7.0)
    sim = Simulator(SimConfig(step_size=TS, initial_state=x0, stale_damping=(20.0, 200.0)))
    torque = sim.hold_stale_torque()
    # T1 = -20 * 3 = -60; T2 = -200 * -2 = 400, clipped to the 300 N*m limit; joint 3 is passive
    assert torque.tolist() == [-60.0, 300.0]
    assert sim.applied_torque.tolist() == [-60.0, 300.0]
    zero = Simulator(SimConfig(step_size=TS, initial_state=x0, stale_damping=(0.0, 0.0)))
    assert zero.hold_stale_torque().tolist() == [0.0, 0.0]


def test_damping_takes_the_energy_out_of_a_robot_without_its_controller():
    """From a swing (5 rad/s on every joint), 5 s without a controller: the damping fallback
    leaves the robot slower than zero torque does (which keeps nearly all its energy)."""
    x0 = (0.6, 5.0, 1.2, 5.0, 0.9, 5.0)
    speeds = {}
    for damping in ((0.0, 0.0), (20.0, 20.0)):
        sim = Simulator(SimConfig(step_size=TS, initial_state=x0, stale_damping=damping))
        for _ in range(5000):
            sim.hold_stale_torque()
            sim.step()
        speeds[damping] = float(np.max(np.abs(sim.state[1::2])))
    assert speeds[(20.0, 20.0)] < 0.5 < speeds[(0.0, 0.0)], speeds
