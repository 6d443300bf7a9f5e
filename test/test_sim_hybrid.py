"""The simulator's hybrid plant: catch (impact), hand-over, fall, events; off by default."""

import math

import numpy as np
import pytest

import brachiation_model as bm
from brachiation_model import RobotParams, hybrid
from brachiation_sim.contact import GripError, HybridStatus
from brachiation_sim.sim_config import SimConfig, SimConfigError
from brachiation_sim.simulator import Simulator

PARAMS = RobotParams(m1=1.2, m2=0.9, l1=1.0, l2=0.9)
PIVOT = (0.0, 2.5)
SPACING = 1.4


def config_at_bar(offset=(SPACING, 0.0), miss=(0.0, 0.0), link3=0.2, **kw):
    """Start with the free gripper ``miss`` away from bar 1 (``offset`` from bar 0), at rest."""
    t1, t2 = hybrid.double_support_configuration((offset[0] + miss[0], offset[1] + miss[1]),
                                                 PARAMS)
    x0 = (t1, 0.0, t2, 0.0, math.pi / 2 - t1 + link3, 0.0)
    bars = (PIVOT[0], PIVOT[1], PIVOT[0] + offset[0], PIVOT[1] + offset[1], PIVOT[0] + 2 * offset[0],
            PIVOT[1])
    return SimConfig(model=PARAMS, initial_state=x0, bars=bars, step_size=1e-3, **kw)


def test_no_bars_is_the_old_plant_bit_for_bit():
    a = Simulator(SimConfig(model=PARAMS, measurement_delay=0.003, angle_noise_sigma=1e-3))
    b = Simulator(SimConfig(model=PARAMS, measurement_delay=0.003, angle_noise_sigma=1e-3,
                            bars=[0.0]))
    for k in range(200):
        for sim in (a, b):
            sim.set_command([3.0 * math.sin(k * 0.01), -2.0])
            sim.step()
        np.testing.assert_array_equal(a.state, b.state)
        np.testing.assert_array_equal(a.measure(), b.measure())
    # and equal to the plain RK4 of the model
    x = np.array(SimConfig().initial_state)
    sim = Simulator(SimConfig(step_size=1e-3))
    for _ in range(50):
        sim.set_command([1.0, -1.0])
        x = bm.rk4_step(x, [1.0, -1.0], 1e-3, RobotParams())
        np.testing.assert_array_equal(sim.step(), x)
    assert sim.status is HybridStatus.HANGING and sim.contact is None and sim.events == []
    with pytest.raises(GripError):
        sim.grip('B', True)


def test_bars_are_checked():
    with pytest.raises(SimConfigError, match='bars'):
        SimConfig(bars=[0.0, 1.0, 2.0])
    with pytest.raises(SimConfigError, match='bars'):
        SimConfig(bars=[0.0, 1.0])          # one bar: nothing to brachiate to
    with pytest.raises(SimConfigError, match='capture_radius'):
        SimConfig(capture_radius=0.0)
    assert SimConfig(bars=[0, 1, 2, 3]).bars == ((0.0, 1.0), (2.0, 3.0))


def test_closed_gripper_within_the_capture_radius_catches_with_an_impact():
    sim = Simulator(config_at_bar(miss=(0.0, -0.02)))
    np.testing.assert_allclose(sim.free_gripper_position(), (PIVOT[0] + SPACING, PIVOT[1] - 0.02),
                               atol=1e-12)
    sim.state = sim.state.copy()
    sim.state[1::2] = (0.4, -0.3, 1.0)        # moving into the bar
    before = sim.state.copy()
    sim.grip('B', True)
    assert sim.status is HybridStatus.DOUBLE_SUPPORT
    expected, lost = hybrid.impact_state(before, PARAMS)
    np.testing.assert_allclose(sim.state, expected, atol=1e-12)
    (event,) = sim.events
    assert (event.kind, event.gripper, event.bar) == ('catch', 'B', 1)
    assert event.energy_lost_j == pytest.approx(lost) and lost > 0.0
    # links 1, 2 stay put in double support whatever the torque; link 3 swings
    sim.set_command([50.0, -80.0])
    for _ in range(100):
        sim.step()
    np.testing.assert_allclose(sim.state[:4], (before[0], 0.0, before[2], 0.0), atol=1e-12)
    assert sim.state[5] != 0.0


def test_open_gripper_or_out_of_radius_does_not_catch():
    sim = Simulator(config_at_bar(miss=(0.0, -0.05)))     # 5 cm away: outside 3 cm
    sim.grip('B', True)
    assert sim.status is HybridStatus.HANGING and sim.events == []
    sim = Simulator(config_at_bar(miss=(0.0, -0.01)))
    for _ in range(10):
        sim.step()
    assert sim.status is HybridStatus.HANGING     # grip B never closed


def test_catch_happens_during_a_step_when_the_gripper_swings_into_the_radius():
    sim = Simulator(config_at_bar(miss=(0.0, -0.08), link3=0.0))
    sim.grip('B', True)
    assert sim.status is HybridStatus.HANGING
    # a PD loop on joints 1, 2 (gravity compensated) moves B up onto the bar
    target = np.array(hybrid.double_support_configuration((SPACING, 0.0), PARAMS))
    start = sim.free_gripper_position()
    for _ in range(2000):
        theta = sim.state[0::2]
        hold = bm.equilibrium_torque(theta, PARAMS)
        sim.set_command(hold + 100.0 * (target - theta[:2]) - 20.0 * sim.state[[1, 3]])
        sim.step()
        if sim.status is HybridStatus.DOUBLE_SUPPORT:
            break
    assert sim.status is HybridStatus.DOUBLE_SUPPORT, (start, sim.free_gripper_position())
    bar = np.array((PIVOT[0] + SPACING, PIVOT[1]))
    assert np.hypot(*(sim.free_gripper_position() - bar)) <= 0.03 + 1e-12


def test_release_after_catch_hands_over_to_the_other_gripper_continuously():
    config = config_at_bar(miss=(0.0, 0.01), measurement_delay=0.0025)
    sim = Simulator(config)
    sim.grip('B', True)
    for _ in range(20):
        sim.step()
    world_before = hybrid.gripper_positions(sim.state, sim.plant, sim.contact.pivot)
    tail_before = bm.kinetic_energy(sim.state, sim.plant)
    sim.grip('A', False)
    assert sim.status is HybridStatus.HANGING
    assert sim.contact.gripper == 'B' and sim.contact.bar == 1
    assert sim.plant == hybrid.swapped_params(PARAMS)
    assert [e.kind for e in sim.events] == ['catch', 'release']
    # the grippers swapped roles in place
    world_after = hybrid.gripper_positions(sim.state, sim.plant, sim.contact.pivot)
    np.testing.assert_allclose(world_after[0], world_before[1], atol=1e-12)
    np.testing.assert_allclose(world_after[1], world_before[0], atol=1e-12)
    assert bm.kinetic_energy(sim.state, sim.plant) == pytest.approx(tail_before, rel=1e-12)
    # the delayed readings are in the new frame too (no 2 pi jumps, continuous)
    reading = sim.measure()
    np.testing.assert_allclose(reading, sim.state[0::2], atol=0.01)
    # the robot now hangs from B and swings freely under zero torque
    sim.hold_zero_torque()
    for _ in range(200):
        sim.step()
    assert sim.status is HybridStatus.HANGING and np.isfinite(sim.state).all()


def test_releasing_the_caught_bar_again_hangs_from_the_first():
    sim = Simulator(config_at_bar())
    sim.grip('B', True)
    sim.grip('B', False)
    assert sim.status is HybridStatus.HANGING and sim.contact.gripper == 'A'
    assert [e.kind for e in sim.events] == ['catch', 'release']


def test_opening_the_only_holding_gripper_is_a_reported_fall_and_freezes_the_plant():
    sim = Simulator(config_at_bar(miss=(0.0, -0.3)))
    sim.grip('A', False)
    assert sim.status is HybridStatus.FALL
    assert [e.kind for e in sim.events] == ['release', 'fall']
    frozen = sim.state.copy()
    sim.set_command([10.0, 10.0])
    for _ in range(10):
        sim.step()                          # no exception, no motion
    np.testing.assert_array_equal(sim.state, frozen)
    sim.grip('B', True)                     # nothing to catch while falling
    assert sim.status is HybridStatus.FALL
    state = sim.hybrid_state()
    assert state.status is HybridStatus.FALL and state.closed == {'A': False, 'B': True}
    sim.reset()
    assert sim.status is HybridStatus.HANGING and sim.events == [] and sim.contact.gripper == 'A'


def test_both_open_after_a_catch_is_a_fall():
    sim = Simulator(config_at_bar())
    sim.grip('B', True)
    sim.grip('A', False)                    # hand-over
    sim.grip('B', False)                    # the last holding gripper
    assert sim.status is HybridStatus.FALL
    assert [e.kind for e in sim.events] == ['catch', 'release', 'release', 'fall']
    with pytest.raises(GripError):
        sim.grip('C', True)
