"""Shipped robot descriptions (config/robots): they load, carry their sources' numbers, and the
paper robot's description is the hand model."""
import math

import numpy as np
import pytest

from brachiation_model import RobotParams, dynamics
from brachiation_model.errors import ModelParameterError
from brachiation_model.kinematics import free_gripper_position
from brachiation_model.robots import ROBOTS_DIR, load_robot, shipped_robots

EXPECTED = {   # name: (joints, actuated indices, effort limits [N m], total mass [kg])
    'paper': (('joint1', 'joint2', 'joint3'), (0, 1), (200.0, 300.0), 2.5),
    'acromonk': (('virtul_joint_hook_1', 'joint_1'), (1,), (3.0,),
                 1.0419 + 0.49759 + 0.1009 + 0.032575),
    'ricmonk': (('virtul_joint_hook_1', 'Joint1', 'Joint3'), (1, 2), (6.0, 6.0),
                0.31253 + 2.63096785521702 + 0.140647941711974 + 0.171894025592926),
    'two_link': (('joint1', 'joint2'), (1,), (3.0,), 1.67),
    'five_link': (tuple(f'joint{i}' for i in range(1, 6)), (1, 2, 4), (6.0, 6.0, 6.0), 2.0),
}


def test_every_shipped_robot_loads_with_its_sources_numbers():
    assert set(shipped_robots()) == set(EXPECTED)
    for name, (joints, actuated, limits, mass) in EXPECTED.items():
        robot = load_robot(name)
        tree = robot.tree
        assert tree.joint_names == joints, name
        assert tree.actuated == actuated, name
        np.testing.assert_allclose(tree.effort_limits, limits, err_msg=name)
        assert tree.masses.sum() == pytest.approx(mass, rel=1e-12), name
        q0 = np.zeros(tree.n)
        for site in list(robot.grippers.values()) + list(robot.bars):
            assert np.all(np.isfinite(tree.site_position(q0, site)))
        if robot.bars:   # bars at -spacing, 0, +spacing along the ladder, all at one height
            xs = sorted(tree.site_position(q0, bar)[0] for bar in robot.bars)
            np.testing.assert_allclose(np.diff(xs), robot.bar_spacing, atol=1e-12)
            assert {round(tree.site_position(q0, b)[1], 12) for b in robot.bars} == {0.0}


def test_ricmonk_and_acromonk_published_figures_are_recorded():
    ric, acro = load_robot('ricmonk'), load_robot('acromonk')
    assert ric.published['cost_of_transport'] == 0.276 and acro.published['cost_of_transport'] == 0.336
    assert min(ric.published['swing_duration_s'].values()) == 2.048
    assert ric.tree.damping.tolist() == [0.0, 0.0, 0.0]


def test_paper_description_is_the_hand_model():
    tree = load_robot('paper').tree
    p = RobotParams()
    rng = np.random.default_rng(2)
    for _ in range(20):
        x = rng.uniform(-3, 3, 6)
        u = rng.uniform(-50, 50, 2)
        np.testing.assert_allclose(tree.x_dot(x, u), dynamics.x_dot(x, u, p), rtol=0, atol=1e-12)
    q = np.array([math.pi / 4, math.pi / 2, math.pi / 4])
    np.testing.assert_allclose(tree.site_position(q, 'gripper') * [1, -1],
                               free_gripper_position(q, p), atol=1e-12)


@pytest.mark.parametrize('name', ['acromonk', 'ricmonk', 'five_link'])
def test_passive_equilibrium_hangs_the_centre_of_mass_below_the_pivot(name):
    """With the actuated joints held, the passive pivot settles with the CoM straight below."""
    tree = load_robot(name).tree
    q = tree.passive_equilibrium(np.full(tree.n, 0.3))
    assert np.max(np.abs(tree.passive_residual(q))) <= 1e-12
    com = tree.masses @ tree.com_positions(q) / tree.masses.sum()
    pivot = tree.joint_positions(q)[0]
    assert abs(com[0] - pivot[0]) < 1e-9 and com[1] > pivot[1]   # e2 is down: below
    u = tree.equilibrium_torque(q)
    x = tree.state(q)
    np.testing.assert_allclose(tree.x_dot(x, u), 0.0, atol=1e-12)


def test_unknown_robot_and_bad_description(tmp_path):
    with pytest.raises(ModelParameterError, match='unknown robot'):
        load_robot('nope')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: bad\nurdf: x.urdf\nchain: {}\n')
    with pytest.raises(ModelParameterError, match='exactly one'):
        load_robot(bad)
    bad.write_text('name: bad\nwheels: 4\n')
    with pytest.raises(ModelParameterError, match='unknown key'):
        load_robot(bad)
    assert load_robot(ROBOTS_DIR / 'ricmonk.urdf').tree.n == 3


def test_a_robot_description_is_read_bounded(tmp_path):
    """robots.py reads through brachiation_model.bounded_yaml: an alias bomb or a list is a
    ModelParameterError naming the file, not a walk of 9**9 nodes."""
    levels = ['a0: &a0 [' + ', '.join(['x'] * 9) + ']']
    for level in range(1, 9):
        aliases = ', '.join([f'*a{level - 1}'] * 9)
        levels.append(f'a{level}: &a{level} [{aliases}]')
    bomb = tmp_path / 'bomb.yaml'
    bomb.write_text('name: bomb\nsites:\n  ' + '\n  '.join(levels) + '\n')
    with pytest.raises(ModelParameterError, match='bomb.yaml.*alias bomb'):
        load_robot(bomb)
    listed = tmp_path / 'listed.yaml'
    listed.write_text('- name\n- chain\n')
    with pytest.raises(ModelParameterError, match='expected a mapping'):
        load_robot(listed)
