"""Energy: conserved without friction/torque, dissipated by friction, balanced by input power."""

import math

import numpy as np
import pytest

import brachiation_model as bm
from brachiation_model import RobotParams

DT = 1e-3  # s, 1 kHz as in the controller loop
FRICTIONLESS = RobotParams(b1=0.0, b2=0.0, b3=0.0)
INITIAL_STATES = [
    [0.3, 0.5, 0.8, -0.4, 1.0, 0.7],
    [math.pi / 2 + 0.5, 0.0, 0.3, 0.0, -0.4, 0.0],
    [0.6, 2.0, -1.0, -3.0, 0.5, 4.0],
    [math.pi / 5, 1.0, 2 * math.pi / 5, -1.0, math.pi / 2 - math.pi / 5, 2.0],
]


def energies(X, p):
    return (np.array([bm.energy(x, p) for x in X]),
            np.array([bm.kinetic_energy(x, p) for x in X]))


@pytest.mark.parametrize('x0', INITIAL_STATES)
def test_energy_conserved_without_friction_or_torque(x0):
    X = bm.integrate(x0, [0.0, 0.0], DT, 10_000, FRICTIONLESS)   # 10 s
    E, K = energies(X, FRICTIONLESS)
    drift = np.abs(E - E[0]).max()
    assert drift <= 1e-6 * abs(E[0]), f'relative drift {drift / abs(E[0]):.2e}'
    # Stricter and independent of the potential's zero reference: relative to the largest
    # kinetic energy reached (the energy actually exchanged).
    assert drift <= 1e-6 * K.max(), f'drift {drift:.2e} J vs max KE {K.max():.2e} J'
    assert K.max() > 0.1   # the test actually moved


@pytest.mark.parametrize('x0', INITIAL_STATES)
def test_friction_never_increases_energy(x0):
    p = RobotParams(b1=0.2, b2=0.1, b3=0.05)
    X = bm.integrate(x0, [0.0, 0.0], DT, 5_000, p)
    E, K = energies(X, p)
    steps = np.diff(E)
    assert steps.max() <= 1e-9 * K.max(), f'energy rose by {steps.max():.2e} J in one step'
    assert E[-1] < E[0] - 1e-3


def _power(x, u, p):
    """Supplied minus dissipated power: u . (th1', th2') - sum b_i th_i'^2 [W]."""
    return (u[0] * x[1] + u[1] * x[3]
            - (p.b1 * x[1] ** 2 + p.b2 * x[3] ** 2 + p.b3 * x[5] ** 2))


def test_energy_rate_equals_power_pointwise():
    p = RobotParams(b1=0.3, b2=0.2, b3=0.1)
    rng = np.random.default_rng(7)
    for _ in range(50):
        x = np.empty(6)
        x[[0, 2, 4]] = rng.uniform(-math.pi, math.pi, 3)
        x[[1, 3, 5]] = rng.uniform(-3, 3, 3)
        u = rng.uniform(-20, 20, 2)
        xd = bm.x_dot(x, u, p)
        h = 1e-6
        dE = (bm.energy(x + h * xd, p) - bm.energy(x - h * xd, p)) / (2 * h)
        assert dE == pytest.approx(_power(x, u, p), rel=1e-6, abs=1e-6)


def test_energy_change_equals_work_along_trajectory():
    p = RobotParams(b1=0.3, b2=0.2, b3=0.1)

    def u_of_t(t):
        return [3.0 * math.sin(2.0 * t), -2.0 * math.cos(3.0 * t)]

    n = 2000  # 2 s
    X = bm.integrate(INITIAL_STATES[0], u_of_t, DT, n, p, substeps=4)
    # The input is piecewise constant over [t_k, t_k+1); integrate the power with it per step
    # by Simpson's rule on a finer sub-grid.
    work = 0.0
    for k in range(n):
        u = u_of_t(k * DT)
        xs = [X[k], bm.rk4_step(X[k], u, DT / 2, p, substeps=2), X[k + 1]]
        work += DT / 6 * (_power(xs[0], u, p) + 4 * _power(xs[1], u, p) + _power(xs[2], u, p))
    dE = bm.energy(X[-1], p) - bm.energy(X[0], p)
    assert dE == pytest.approx(work, rel=1e-6, abs=1e-7)
    assert abs(work) > 0.1


def test_energy_zero_reference_and_minimum():
    p = RobotParams()
    H = p.l1 + p.l2
    hanging = [math.pi / 2, 0, 0, 0, 0, 0]
    expected = p.g * (p.m1 * (H - p.l1 / 2) + p.m2 * (H - p.l1 - p.l2 / 2)
                      + p.m3 * (H - p.l1 - p.l3 / 2))
    assert bm.energy(hanging, p) == pytest.approx(expected)
    rng = np.random.default_rng(3)
    for _ in range(100):
        th = rng.uniform(-math.pi, math.pi, 3)
        assert bm.potential_energy(th, p) >= bm.energy(hanging, p) - 1e-12
    x = [0.2, 1.0, 0.3, -2.0, 0.4, 0.5]
    th, w = np.array(x[0::2]), np.array(x[1::2])
    assert bm.kinetic_energy(x, p) == pytest.approx(0.5 * w @ bm.mass_matrix(th, p) @ w)
