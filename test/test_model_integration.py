"""RK4: sub-stepping, 4th-order convergence, integrate() with constant and callable inputs."""

import math

import numpy as np
import pytest

import brachiation_model as bm
from brachiation_model import ModelInputError, RobotParams

P = RobotParams()
X0 = np.array([0.3, 0.5, 0.8, -0.4, 1.0, 0.7])
U = np.array([1.5, -0.7])


def test_rk4_step_matches_hand_written_rk4():
    dt = 1e-2

    def f(x):
        return bm.x_dot(x, U, P)

    k1 = f(X0)
    k2 = f(X0 + dt / 2 * k1)
    k3 = f(X0 + dt / 2 * k2)
    k4 = f(X0 + dt * k3)
    expected = X0 + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(bm.rk4_step(X0, U, dt, P), expected, rtol=1e-14, atol=1e-14)


def test_substeps_equal_repeated_small_steps():
    x = X0
    for _ in range(4):
        x = bm.rk4_step(x, U, 0.01 / 4, P)
    np.testing.assert_allclose(bm.rk4_step(X0, U, 0.01, P, substeps=4), x, rtol=1e-13,
                               atol=1e-13)


def test_fourth_order_convergence():
    T = 0.5
    ref = bm.integrate(X0, U, T / 400, 400, P, substeps=8)[-1]
    errs = []
    for n in (25, 50, 100):
        errs.append(np.abs(bm.integrate(X0, U, T / n, n, P)[-1] - ref).max())
    ratios = [errs[i] / errs[i + 1] for i in range(2)]
    for r in ratios:
        assert 12.0 < r < 20.0, (errs, ratios)   # 2^4 = 16


def test_integrate_shapes_and_constant_input():
    X = bm.integrate(X0, U, 1e-3, 10, P)
    assert X.shape == (11, 6)
    np.testing.assert_array_equal(X[0], X0)
    x = X0
    for k in range(10):
        x = bm.rk4_step(x, U, 1e-3, P)
        np.testing.assert_allclose(X[k + 1], x, rtol=1e-15, atol=1e-15)
    assert bm.integrate(X0, U, 1e-3, 0, P).shape == (1, 6)


def test_integrate_callable_input_zero_order_hold():
    calls = []

    def u_of_t(t):
        calls.append(t)
        return np.array([math.sin(t), math.cos(t)])

    X = bm.integrate(X0, u_of_t, 0.01, 5, P, substeps=2, t0=1.0)
    np.testing.assert_allclose(calls, 1.0 + 0.01 * np.arange(5))
    x = X0
    for k in range(5):
        x = bm.rk4_step(x, u_of_t(1.0 + 0.01 * k), 0.01, P, substeps=2)
        np.testing.assert_allclose(X[k + 1], x, rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize('kwargs', [
    dict(dt=0.0), dict(dt=-1e-3), dict(dt=math.nan), dict(n_steps=-1), dict(n_steps=2.5),
    dict(substeps=0), dict(x0=[0.0] * 5), dict(u=[1.0, math.nan]), dict(u=[1.0]),
])
def test_integrate_rejects_bad_arguments(kwargs):
    args = dict(x0=X0, u=U, dt=1e-3, n_steps=3)
    args.update(kwargs)
    with pytest.raises(ModelInputError):
        bm.integrate(args['x0'], args['u'], args['dt'], args['n_steps'], P,
                     substeps=kwargs.get('substeps', 1))


def test_rk4_step_does_not_modify_input_and_returns_array():
    x = X0.copy()
    out = bm.rk4_step(x, [0.0, 0.0], 1e-3, P)
    np.testing.assert_array_equal(x, X0)
    assert isinstance(out, np.ndarray) and out.shape == (6,)
    out2 = bm.rk4_step(list(X0), (0.0, 0.0), 1e-3, P)
    np.testing.assert_array_equal(out, out2)
