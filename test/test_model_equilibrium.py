"""Equilibria: gravity-holding torques, the passive-joint condition, the paper's setpoints."""

import math

import numpy as np
import pytest

import brachiation_model as bm
from brachiation_model import RobotParams

PAPER_DIVISORS = (5.0, 4.0, 3.5, 3.0, 2.6, 4.2, 3.8)   # setpoints [pi/a, 2 pi/a, pi/2 - pi/a]


def setpoint(a):
    return np.array([math.pi / a, 2 * math.pi / a, math.pi / 2 - math.pi / a])


@pytest.mark.parametrize('a', PAPER_DIVISORS)
def test_paper_setpoints_are_passive_equilibria(a):
    p = RobotParams()
    th = setpoint(a)
    assert bm.is_passive_equilibrium(th, p)
    assert abs(bm.passive_joint_residual(th, p)) < 1e-15
    # Perturbed plants too: the condition (link 3 vertical) is geometric.
    assert bm.is_passive_equilibrium(th, p.scaled(inertia_scale=(1.6, 1.6, 1.6),
                                                  mass_scale=(1.3, 0.8, 2.0)))


@pytest.mark.parametrize('a', PAPER_DIVISORS)
def test_equilibrium_torque_holds_robot_still(a):
    p = RobotParams()
    th = setpoint(a)
    u = bm.equilibrium_torque(th, p)
    assert u.shape == (2,)
    np.testing.assert_allclose(u, bm.gravity(th, p)[:2], rtol=0, atol=0)
    x0 = np.array([th[0], 0.0, th[1], 0.0, th[2], 0.0])
    np.testing.assert_allclose(bm.x_dot(x0, u, p), 0.0, atol=1e-13)
    X = bm.integrate(x0, u, 1e-3, 2000, p)   # 2 s
    drift = np.abs(X - x0).max()
    assert drift < 1e-9, f'setpoint a={a}: drift {drift:.2e}'


def test_non_equilibrium_configuration_reported_and_moves():
    p = RobotParams()
    th = np.array([math.pi / 5, 2 * math.pi / 5, 0.0])   # link 3 not vertical
    G3 = bm.passive_joint_residual(th, p)
    assert G3 == pytest.approx(-p.m3 * p.g * p.l3 / 2 * math.cos(th[0] + th[2]))
    assert abs(G3) > 0.1
    assert not bm.is_passive_equilibrium(th, p)
    assert bm.is_passive_equilibrium(th, p, tol=abs(G3) * 1.01)   # tol is in N m
    x0 = np.array([th[0], 0.0, th[1], 0.0, th[2], 0.0])
    X = bm.integrate(x0, bm.equilibrium_torque(th, p), 1e-3, 200, p)
    assert np.abs(X[-1] - x0).max() > 1e-3   # link 3 swings despite the holding torques


def test_hanging_straight_down_needs_no_torque_and_is_stable():
    p = RobotParams()
    th = [math.pi / 2, 0.0, 0.0]
    np.testing.assert_allclose(bm.equilibrium_torque(th, p), 0.0, atol=1e-14)
    assert bm.is_passive_equilibrium(th, p)
    x0 = np.array([math.pi / 2 + 0.05, 0.0, -0.05, 0.0, 0.05, 0.0])
    X = bm.integrate(x0, [0.0, 0.0], 1e-3, 20_000, p)   # 20 s with friction
    rest = np.array([math.pi / 2, 0, 0, 0, 0, 0])
    assert np.abs(X[:, [0, 2, 4]] - rest[[0, 2, 4]]).max() < 0.1   # angles stay near
    e_min = bm.energy(rest, p)
    excess = [bm.energy(x, p) - e_min for x in X[::1000]]
    assert min(excess) >= 0.0                     # rest is the energy minimum
    assert excess[-1] < 0.5 * excess[0]           # and friction drains the excess
