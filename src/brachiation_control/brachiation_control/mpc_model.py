r"""The robot's equations of motion in CasADi symbols, for the MPC (:mod:`.mpc_controller`).

Derived here by Lagrange's equations from the same :class:`~brachiation_model.RobotParams`
(masses, lengths, inertias, friction, ``g``) and the same kinematics as
:func:`brachiation_model.com_positions` (pivot at ``(0, H)``, ``H = l1 + l2``; link 1 at the
absolute angle ``th1``, links 2 and 3 at ``th1 + th2`` and ``th1 + th3``, angles from the
horizontal, positive downward), not copied from the hand-derived closed forms of
:mod:`brachiation_model.dynamics`, so that the test holding the two equal (1e-12) is an
independent check of both:

.. math::

    T = \sum_i \tfrac12 m_i |\dot p_i|^2 + \tfrac12 I_i \omega_i^2, \qquad
    V = g \sum_i m_i y_i, \qquad
    M(\theta) = \frac{\partial^2 T}{\partial\dot\theta^2},

    M\ddot\theta = S u - \frac{\partial^2 T}{\partial\dot\theta\,\partial\theta}\dot\theta
                   + \frac{\partial T}{\partial\theta} - \frac{\partial V}{\partial\theta}
                   - \operatorname{diag}(b)\dot\theta,

with ``S = [[1, 0], [0, 1], [0, 0]]`` (joint 3 passive): ``x_dot = f(x) + g(x) u`` with
``x = [th1, dth1, th2, dth2, th3, dth3]`` [rad, rad/s], ``u = [T1, T2]`` [N m].

Core module: CasADi, numpy and ``brachiation_model`` only; no I/O. Only the paper's 3-link
robot.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from brachiation_model import RobotParams
from brachiation_model.params import PAPER

__all__ = ['MpcModelError', 'PARAMETER_NAMES', 'parameter_vector', 'continuous_dynamics',
           'drift_and_input', 'rk4_map', 'linearised_step']


class MpcModelError(ValueError):
    """The MPC's model cannot be built for these parameters (another robot than the paper's)."""


PARAMETER_NAMES = ('m1', 'm2', 'm3', 'l1', 'l2', 'l3', 'I1', 'I2', 'I3', 'b1', 'b2', 'b3', 'g')
"""The model's parameters, in the order of :func:`parameter_vector` (an input of the Functions, so
one compiled Function serves every parameter set: a plant variant, the other gripper's model)."""


def parameter_vector(params: RobotParams) -> np.ndarray:
    """``params`` as the vector of :data:`PARAMETER_NAMES` (kg, m, kg m^2, N m s, m/s^2).

    Raises
    ------
    MpcModelError
        ``params`` is not the paper's 3-link robot.
    """
    if params.robot != PAPER:
        raise MpcModelError(f'the MPC model is the paper\'s 3-link robot; got robot '
                            f'{params.robot!r}')
    return np.array([float(getattr(params, name)) for name in PARAMETER_NAMES])


def _symbolic_x_dot(x: ca.SX, u: ca.SX, p: ca.SX) -> ca.SX:
    """``x_dot`` (6,) as an SX expression of ``x`` (6,), ``u`` (2,) and the parameters ``p``
    (:data:`PARAMETER_NAMES`), by Lagrange."""
    m1, m2, m3, l1, l2, l3, i1, i2, i3, b1, b2, b3, g = (p[k] for k in range(13))
    q = ca.vertcat(x[0], x[2], x[4])
    qd = ca.vertcat(x[1], x[3], x[5])
    t1, t2, t3 = q[0], q[1], q[2]
    height = l1 + l2
    ex, ey = l1 * ca.cos(t1), height - l1 * ca.sin(t1)
    com = [ca.vertcat(0.5 * ex, height - 0.5 * l1 * ca.sin(t1)),
           ca.vertcat(ex + 0.5 * l2 * ca.cos(t1 + t2), ey - 0.5 * l2 * ca.sin(t1 + t2)),
           ca.vertcat(ex + 0.5 * l3 * ca.cos(t1 + t3), ey - 0.5 * l3 * ca.sin(t1 + t3))]
    omega = [qd[0], qd[0] + qd[1], qd[0] + qd[2]]
    kinetic = 0.0
    potential = 0.0
    for m, inertia, c, w in zip((m1, m2, m3), (i1, i2, i3), com, omega):
        v = ca.jtimes(c, q, qd)                     # CoM velocity (d c / d q) dq
        kinetic += 0.5 * m * ca.dot(v, v) + 0.5 * inertia * w * w
        potential += g * m * c[1]
    dT_dqd = ca.gradient(kinetic, qd)
    mass = ca.jacobian(dT_dqd, qd)
    rhs = (ca.vertcat(u[0], u[1], 0.0) - ca.jtimes(dT_dqd, q, qd) + ca.gradient(kinetic, q)
           - ca.gradient(potential, q) - ca.vertcat(b1, b2, b3) * qd)
    qdd = ca.solve(mass, rhs)
    return ca.vertcat(qd[0], qdd[0], qd[1], qdd[1], qd[2], qdd[2])


def _symbols():
    return ca.SX.sym('x', 6), ca.SX.sym('u', 2), ca.SX.sym('p', len(PARAMETER_NAMES))


def continuous_dynamics(params: RobotParams) -> ca.Function:
    """``F(x, u) -> x_dot``: the model's state derivative as a CasADi Function."""
    x, u, _p = _symbols()
    xd = _symbolic_x_dot(x, u, ca.DM(parameter_vector(params)))
    return ca.Function('x_dot', [x, u], [xd], ['x', 'u'], ['x_dot'])


def drift_and_input(params: RobotParams) -> ca.Function:
    """``F(x) -> (f, g)`` of ``x_dot = f(x) + g(x) u`` (what :func:`brachiation_model.f_g`
    returns), from the Lagrangian model."""
    x, u, _p = _symbols()
    xd = _symbolic_x_dot(x, u, ca.DM(parameter_vector(params)))
    f = ca.substitute(xd, u, ca.DM.zeros(2))
    return ca.Function('f_g', [x], [f, ca.jacobian(xd, u)], ['x'], ['f', 'g'])


def rk4_map(params: RobotParams, step: float, substeps: int = 1) -> ca.Function:
    """``Phi(x, u) -> x+``: ``substeps`` classical RK4 steps of ``step / substeps`` [s] each,
    the input held (zero-order hold, as the plant's ``rk4_step`` over a control period)."""
    x, u = ca.SX.sym('x', 6), ca.SX.sym('u', 2)
    xd = continuous_dynamics(params)
    h = step / substeps
    xk = x
    for _ in range(substeps):
        k1 = xd(xk, u)
        k2 = xd(xk + 0.5 * h * k1, u)
        k3 = xd(xk + 0.5 * h * k2, u)
        k4 = xd(xk + h * k3, u)
        xk = xk + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return ca.Function('rk4', [x, u], [xk], ['x', 'u'], ['x_next'])


def linearised_step(step: float) -> ca.Function:
    """``L(x, u, p) -> (x+, A_d, B_d)``: one RK4 step of ``step`` [s] of the model with the
    parameters ``p`` (:func:`parameter_vector`), input held, and its exact Jacobians
    ``d x+ / d x`` (6x6) and ``d x+ / d u`` (6x2), by CasADi's AD."""
    x, u, p = _symbols()
    x_dot = ca.Function('x_dot', [x, u, p], [_symbolic_x_dot(x, u, p)])
    k1 = x_dot(x, u, p)
    k2 = x_dot(x + 0.5 * step * k1, u, p)
    k3 = x_dot(x + 0.5 * step * k2, u, p)
    k4 = x_dot(x + step * k3, u, p)
    x_next = x + (step / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return ca.Function('rk4_linearised', [x, u, p],
                       [x_next, ca.jacobian(x_next, x), ca.jacobian(x_next, u)],
                       ['x', 'u', 'p'], ['x_next', 'A', 'B'])
