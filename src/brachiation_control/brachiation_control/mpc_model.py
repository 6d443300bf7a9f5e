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

Core module: CasADi and ``brachiation_model`` only; no I/O. Only the paper's 3-link robot.
"""
from __future__ import annotations

import casadi as ca

from brachiation_model import RobotParams
from brachiation_model.params import PAPER

__all__ = ['MpcModelError', 'continuous_dynamics', 'drift_and_input', 'rk4_map', 'linearised_step']


class MpcModelError(ValueError):
    """The MPC's model cannot be built for these parameters (another robot than the paper's)."""


def _symbolic_x_dot(x: ca.SX, u: ca.SX, params: RobotParams) -> ca.SX:
    """``x_dot`` (6,) as an SX expression of ``x`` (6,) and ``u`` (2,), by Lagrange."""
    if params.robot != PAPER:
        raise MpcModelError(f'the MPC model is the paper\'s 3-link robot; got robot '
                            f'{params.robot!r}')
    p = params
    q = ca.vertcat(x[0], x[2], x[4])
    qd = ca.vertcat(x[1], x[3], x[5])
    t1, t2, t3 = q[0], q[1], q[2]
    height = p.l1 + p.l2
    ex, ey = p.l1 * ca.cos(t1), height - p.l1 * ca.sin(t1)
    com = [ca.vertcat(0.5 * ex, height - 0.5 * p.l1 * ca.sin(t1)),
           ca.vertcat(ex + 0.5 * p.l2 * ca.cos(t1 + t2), ey - 0.5 * p.l2 * ca.sin(t1 + t2)),
           ca.vertcat(ex + 0.5 * p.l3 * ca.cos(t1 + t3), ey - 0.5 * p.l3 * ca.sin(t1 + t3))]
    omega = [qd[0], qd[0] + qd[1], qd[0] + qd[2]]
    masses, inertias = (p.m1, p.m2, p.m3), (p.I1, p.I2, p.I3)
    kinetic = 0.0
    potential = 0.0
    for m, inertia, c, w in zip(masses, inertias, com, omega):
        v = ca.jtimes(c, q, qd)                     # CoM velocity (d c / d q) dq
        kinetic += 0.5 * m * ca.dot(v, v) + 0.5 * inertia * w * w
        potential += p.g * m * c[1]
    dT_dqd = ca.gradient(kinetic, qd)
    mass = ca.jacobian(dT_dqd, qd)
    rhs = (ca.vertcat(u[0], u[1], 0.0) - ca.jtimes(dT_dqd, q, qd) + ca.gradient(kinetic, q)
           - ca.gradient(potential, q) - ca.vertcat(p.b1, p.b2, p.b3) * qd)
    qdd = ca.solve(mass, rhs)
    return ca.vertcat(qd[0], qdd[0], qd[1], qdd[1], qd[2], qdd[2])


def continuous_dynamics(params: RobotParams) -> ca.Function:
    """``F(x, u) -> x_dot``: the model's state derivative as a CasADi Function."""
    x, u = ca.SX.sym('x', 6), ca.SX.sym('u', 2)
    return ca.Function('x_dot', [x, u], [_symbolic_x_dot(x, u, params)], ['x', 'u'], ['x_dot'])


def drift_and_input(params: RobotParams) -> ca.Function:
    """``F(x) -> (f, g)`` of ``x_dot = f(x) + g(x) u`` (what :func:`brachiation_model.f_g`
    returns), from the Lagrangian model."""
    x, u = ca.SX.sym('x', 6), ca.SX.sym('u', 2)
    xd = _symbolic_x_dot(x, u, params)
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


def linearised_step(params: RobotParams, step: float) -> ca.Function:
    """``L(x, u) -> (x+, A_d, B_d)``: one RK4 step of ``step`` [s] (:func:`rk4_map`) and its exact
    Jacobians ``d x+ / d x`` (6x6) and ``d x+ / d u`` (6x2), by CasADi's AD."""
    x, u = ca.SX.sym('x', 6), ca.SX.sym('u', 2)
    x_next = rk4_map(params, step)(x, u)
    return ca.Function('rk4_linearised', [x, u],
                       [x_next, ca.jacobian(x_next, x), ca.jacobian(x_next, u)],
                       ['x', 'u'], ['x_next', 'A', 'B'])
