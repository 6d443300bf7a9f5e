"""Serial-chain brachiation (RicMonk, AcroMonk): the hand-over, the catch, one planned swing.

:mod:`brachiation_model.chain_swap` describes the chain from its other gripper (checked: every
point keeps its place, the kinetic energy after a catch is the same in both descriptions, twice
reversed is the given chain); :func:`catch_impact` stops the catching hook and loses energy;
:mod:`brachiation_planner.tree_collocation` plans one RicMonk swing from double support on the
back bar to the front bar (0.34 m, their torque limit), and the in-process ladder
(:mod:`brachiation_experiments.tree_ladder`) tracks it with the per-tick H-infinity feedback and
catches the bar within the issue's goals (<= 2.0 s, cost of transport <= 0.25, torque <= 6 N m).
"""
import numpy as np
import pytest

from brachiation_experiments.tree_ladder import TreeLadderConfig, run_tree_ladder
from brachiation_model import ModelInputError
from brachiation_model.chain_swap import (catch_impact, reverse_chain, site_jacobian,
                                          site_velocity)
from brachiation_model.planar_builders import paper_tree
from brachiation_model.robots import load_robot
from brachiation_planner.tree_collocation import double_support_rest, reach_configuration

ROBOTS = ('ricmonk', 'acromonk')


def _robot(name):
    robot = load_robot(name)
    return robot, robot.tree, robot.grippers['grasping'], robot.grippers['free']


@pytest.mark.parametrize('name', ROBOTS)
def test_site_jacobian_is_the_derivative_of_the_site_position(name):
    _robot_, tree, _grasp, free = _robot(name)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(-2.0, 2.0, tree.n)
        step = 1e-6
        numeric = np.array([(tree.site_position(q + step * e, free)
                             - tree.site_position(q - step * e, free)) / (2 * step)
                            for e in np.eye(tree.n)]).T
        np.testing.assert_allclose(site_jacobian(tree, q, free), numeric, rtol=0, atol=1e-8)


@pytest.mark.parametrize('name', ROBOTS)
def test_catch_stops_the_hook_and_the_reversed_chain_is_the_same_robot(name):
    _robot_, tree, grasp, free = _robot(name)
    swap = reverse_chain(tree, grasp, free)
    twice = reverse_chain(swap.tree, swap.grasping, swap.free)
    rng = np.random.default_rng(2)
    for _ in range(5):
        x = rng.uniform(-1.5, 1.5, tree.state_dim)
        caught, lost = catch_impact(tree, x, free)
        np.testing.assert_array_equal(caught[0::2], x[0::2])
        np.testing.assert_allclose(site_velocity(tree, caught, free), 0.0, atol=1e-12)
        assert lost >= 0.0
        assert tree.kinetic_energy(x) - tree.kinetic_energy(caught) == pytest.approx(lost)
        y = swap.state(caught)
        q, q_rev = caught[0::2], y[0::2]
        # every point in place: the CoMs relative to the new pivot, links in reversed order
        pivot = tree.site_position(q, free)
        np.testing.assert_allclose(tree.com_positions(q) - pivot,
                                   swap.tree.com_positions(q_rev)[::-1], atol=1e-12)
        np.testing.assert_allclose(swap.tree.site_position(q_rev, swap.free),
                                   tree.site_position(q, grasp) - pivot, atol=1e-12)
        assert swap.tree.kinetic_energy(y) == pytest.approx(tree.kinetic_energy(caught),
                                                             rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(twice.state(y), caught, atol=1e-12)
        u = rng.uniform(-1.0, 1.0, tree.m)
        np.testing.assert_allclose(twice.tree.x_dot(x, twice.input(swap.input(u))),
                                   tree.x_dot(x, u), rtol=1e-12, atol=1e-12)


def test_reverse_chain_refuses_a_tree_and_an_actuated_root():
    tree = paper_tree()                       # a branch at the pivot, wrist motor at the root
    with pytest.raises(ModelInputError):
        reverse_chain(tree, 'pivot', 'gripper')


def test_double_support_rest_reaches_the_back_bar_with_the_tail_hanging():
    robot, tree, _grasp, free = _robot('ricmonk')
    q = double_support_rest(tree, free, (-0.34, 0.0), np.array([0.5, -0.5, 2.0]))
    np.testing.assert_allclose(tree.site_position(q, free), (-0.34, 0.0), atol=1e-12)
    jac = site_jacobian(tree, q, free)
    null = np.linalg.svd(jac)[2][-1]          # the motion that keeps the hook on the bar
    assert abs(tree.gravity_torque(q) @ null) < 1e-6     # V stationary along it: at rest
    with pytest.raises(Exception, match='cannot reach'):
        reach_configuration(tree, free, (2.0, 0.0), np.zeros(3))


@pytest.mark.long   # 1-6 min of collocation: `make test-long`, not `make test`
def test_one_ricmonk_swing_catches_the_front_bar_within_the_goals():
    result = run_tree_ladder(TreeLadderConfig(robot='ricmonk', swings=1))
    (swing,) = result.swings
    assert swing.success, swing.reason
    assert swing.duration_s <= 2.0
    assert swing.cost_of_transport <= 0.25
    assert swing.peak_torque <= 6.0
    assert swing.catch_distance_m <= 0.01
