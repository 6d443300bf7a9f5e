"""Swing planner: a collocation plan satisfies the dynamics to the collocation tolerance and its
constraints; the cache; the quasi-static baseline; bending a plan onto a shifted geometry."""

import math

import numpy as np
import pytest

import brachiation_model as bm
from brachiation_model import RobotParams, hybrid
from brachiation_model.angles import wrap_angle
from brachiation_planner import collocation
from brachiation_planner.collocation import SwingProblem, plan_swing, trapezoid_defects
from brachiation_planner.quasi_static import passive_residual, quasi_static_swing
from brachiation_planner.swing_plan import SwingPlan, blended

PARAMS = RobotParams()
REST = (math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0)
PROBLEM = SwingProblem(start=REST, target=(1.4, 0.0), params=PARAMS, rate_limit=4.0)


@pytest.fixture(scope='module')
def first_swing():
    return plan_swing(PROBLEM)


def test_plan_satisfies_the_dynamics_to_the_collocation_tolerance(first_swing):
    plan = first_swing
    assert plan.converged, plan.message
    defects = trapezoid_defects(plan.states, plan.torques, plan.times, PARAMS)
    assert np.abs(defects).max() <= 100 * PROBLEM.tolerance
    assert plan.max_defect == pytest.approx(max(np.abs(defects).max(), 0.0), abs=1e-9)
    # independent check: RK4 of the plan's first-order-hold torques from its start stays on the
    # planned states within the trapezoid rule's O(h^2) error
    fine = 20
    x = np.array(plan.states[0])
    worst = 0.0
    for k in range(len(plan.times) - 1):
        h = (plan.times[k + 1] - plan.times[k]) / fine
        for j in range(fine):
            s = (j + 0.5) / fine
            u = (1 - s) * plan.torques[k] + s * plan.torques[k + 1]
            x = bm.rk4_step(x, u, h, PARAMS)
        worst = max(worst, np.abs(x[0::2] - plan.states[k + 1, 0::2]).max())
    assert worst < 0.05, f'open-loop rollout leaves the plan by {worst:.3f} rad'


def test_plan_meets_start_goal_approach_and_limits(first_swing):
    plan = first_swing
    np.testing.assert_allclose(plan.states[0], REST, atol=1e-8)
    end = plan.states[-1]
    np.testing.assert_allclose(hybrid.gripper_positions(end, PARAMS)[1],
                               (1.4, PARAMS.l1 + PARAMS.l2), atol=1e-6)
    assert np.linalg.norm(hybrid.free_gripper_velocity(end, PARAMS)) <= \
        PROBLEM.approach_speed + 1e-6
    limits = np.array(PARAMS.torque_limits) * PROBLEM.torque_fraction
    assert np.all(np.abs(plan.torques) <= limits + 1e-9)
    assert np.all(np.abs(plan.states[:, 1::2]) <= PROBLEM.rate_limit + 1e-9)
    assert plan.duration == pytest.approx(PROBLEM.duration)
    # the elbow arrives bent below the bars (the double-support pose)
    target = hybrid.double_support_configuration((1.4, 0.0), PARAMS)
    np.testing.assert_allclose([wrap_angle(end[0]), wrap_angle(end[2])], target,
                               atol=1e-5)


def test_plans_are_cached_by_their_inputs(first_swing, tmp_path):
    assert plan_swing(PROBLEM) is first_swing            # LRU: same inputs, same plan
    on_disk = plan_swing(PROBLEM, cache_dir=tmp_path)
    (path,) = tmp_path.glob('swing-*.npz')
    assert PROBLEM.key() in path.name
    collocation._cached.cache_clear()
    again = plan_swing(PROBLEM, cache_dir=tmp_path)      # from the file, not re-planned
    assert collocation._cached.cache_info().currsize == 0
    np.testing.assert_array_equal(again.states, on_disk.states)
    np.testing.assert_array_equal(again.torques, on_disk.torques)
    other = SwingProblem(start=REST, target=(1.4, 0.0), params=PARAMS, rate_limit=4.0,
                         duration=1.7)
    assert other.key() != PROBLEM.key()


def test_steady_swing_from_the_previous_bar(first_swing):
    swapped = hybrid.swapped_params(PARAMS)
    t1, t2 = hybrid.double_support_configuration((-1.4, 0.0), swapped)
    start = (t1, 0.0, t2, 0.0, math.pi / 2 - t1, 0.0)
    plan = plan_swing(SwingProblem(start=start, target=(1.4, 0.0), params=swapped,
                                   rate_limit=4.0))
    assert plan.converged
    end = plan.states[-1]
    np.testing.assert_allclose(hybrid.gripper_positions(end, swapped)[1],
                               (1.4, swapped.l1 + swapped.l2), atol=1e-6)
    # the elbow swings through straight, never folding link 2 over the held bar
    assert np.all(np.abs(plan.states[:, 2]) < 0.9 * math.pi)


def test_quasi_static_path_goes_through_passive_equilibria():
    plan = quasi_static_swing(REST[0::2], (1.4, 0.0), PARAMS, duration=6.0, nodes=61)
    np.testing.assert_allclose(plan.states[:, 0] + plan.states[:, 4], math.pi / 2, atol=1e-12)
    np.testing.assert_allclose(hybrid.gripper_positions(plan.states[-1], PARAMS)[1],
                               (1.4, 2.0), atol=1e-12)
    np.testing.assert_allclose(plan.states[[0, -1]][:, 1::2], 0.0, atol=1e-12)
    # at rest the torques are the equilibrium torques
    np.testing.assert_allclose(plan.torques[-1],
                               bm.equilibrium_torque(plan.states[-1, 0::2], PARAMS), atol=1e-9)
    # slower is more nearly passive: the residual (friction ~ 1/T, inertia ~ 1/T^2) shrinks
    slow = quasi_static_swing(REST[0::2], (1.4, 0.0), PARAMS, duration=12.0, nodes=121)
    assert passive_residual(slow, PARAMS) < 0.5 * passive_residual(plan, PARAMS)
    with pytest.raises(ValueError):
        quasi_static_swing(REST[0::2], (1.4, 0.0), PARAMS, duration=0.0)


def test_blended_plan_moves_its_ends_and_keeps_link_3(first_swing):
    bent = blended(first_swing, (0.01, -0.02), (0.003, 0.004), t0=5.0)
    assert bent.times[0] == 5.0 and bent.duration == pytest.approx(first_swing.duration)
    np.testing.assert_allclose(bent.states[0, [0, 2]] - first_swing.states[0, [0, 2]],
                               (0.01, -0.02), atol=1e-12)
    np.testing.assert_allclose(bent.states[-1, [0, 2]] - first_swing.states[-1, [0, 2]],
                               (0.003, 0.004), atol=1e-12)
    np.testing.assert_allclose(bent.states[:, 0] + bent.states[:, 4],
                               first_swing.states[:, 0] + first_swing.states[:, 4], atol=1e-12)
    # rates are the time derivative of the added offset (zero at both ends)
    np.testing.assert_allclose(bent.states[[0, -1], 1], first_swing.states[[0, -1], 1],
                               atol=1e-12)
    offset = bent.states[:, 0] - first_swing.states[:, 0]
    rate = bent.states[:, 1] - first_swing.states[:, 1]
    np.testing.assert_allclose(np.gradient(offset, bent.times), rate, atol=2e-3)


def test_swing_plan_and_problem_are_checked():
    with pytest.raises(ValueError, match='N >= 2'):
        SwingPlan(times=[0.0], states=np.zeros((1, 6)), torques=np.zeros((1, 2)))
    with pytest.raises(ValueError, match='increase'):
        SwingPlan(times=[0.0, 0.0], states=np.zeros((2, 6)), torques=np.zeros((2, 2)))
    with pytest.raises(ValueError, match='duration'):
        SwingProblem(start=REST, target=(1.4, 0.0), duration=0.0)
    plan = SwingPlan(times=[0.0, 1.0], states=np.zeros((2, 6)), torques=np.zeros((2, 2)))
    with pytest.raises(ValueError):
        plan.states[0, 0] = 1.0                         # frozen arrays
