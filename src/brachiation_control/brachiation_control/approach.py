r"""Approach shaping: a rest-to-rest reference from the current state to a new setpoint.

A setpoint step fed straight to the feedback ``u = u_d - K (x - x_d)`` gives an error of up to a
radian; the angle-error limit (``max_angle_error``) bounds what the gain sees, but the actuated
joints still arrive within about 0.7 s and stop, and the passive link 3, a pendulum hanging from
the end of link 1, is left swinging by up to 0.4 rad. Its swing, which the feedback damps only
slowly (about a factor 0.46 per half period of 0.6 s), is what sets the settling time of every
paper schedule (3.2-3.6 s after the step, the actuated joints settle within 1.3 s).

:func:`plan_approach` instead plans a motion of the model that starts at the current state and
ends at rest at the setpoint, passive joint included, over a duration ``T``:

* joint 2 (actuated, not coupled to joint 3: ``M23 = 0``): the quintic (minimum-jerk) profile
  :math:`\theta_2(t) = \theta_{2,0} + \dot\theta_{2,0} t + \dots` with the state's angle and rate
  at ``t = 0``, zero acceleration there, and the setpoint at rest at ``t = T``;
* joint 1: the same quintic plus two bumps that leave its boundary values untouched,

  .. math:: \theta_1(t) = q_1(t) + c_1 s^3 (1-s)^3 + c_2 s^4 (1-s)^3, \qquad s = t / T;

* joint 3 (passive): the model's own response, the passive row of
  :math:`M \ddot\theta + C + G + F_v = S u`,

  .. math:: \ddot\theta_3 = -\frac{M_{13}(\theta_3) \ddot\theta_1 + h_3 \sin\theta_3
            \dot\theta_1^2 - g_3 \cos(\theta_1 + \theta_3) + b_3 \dot\theta_3}{M_{33}},

  integrated by RK4 along :math:`\theta_1(t)` from the state's ``θ3, θ̇3``; ``c1, c2`` are found by
  Broyden's method (from a finite-difference Jacobian) so that :math:`\theta_3(T) = \theta_{3,d}` and
  :math:`\dot\theta_3(T) = 0` -- the swing is planned away, not left for the feedback.

The result is a :class:`~brachiation_control.reference.ReferenceTrajectory` (knots every
``T / steps``, with their accelerations), whose feedforward is the inverse dynamics of the
model (it holds every joint's equation, so on the nominal model the tracking error stays ~0).
The duration is ``T = max(min_time, 1.875 D / max_rate)`` with ``D`` the largest actuated-angle
distance (1.875 D / T is the quintic's peak rate); it is lengthened by ``sqrt`` of the excess
while the planned torques exceed ``torque_fraction`` of the limits (accelerations scale as
``1/T²``) or the passive swing cannot be planned.

Core module: numpy and ``brachiation_model`` only; no I/O.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from brachiation_model.params import RobotParams

from .controller_config import ControllerInputError
from .reference import ReferenceTrajectory

__all__ = ['ApproachError', 'ApproachLimits', 'plan_approach', 'approach_duration',
           'QUINTIC_PEAK_RATE']

QUINTIC_PEAK_RATE = 1.875
"""Peak rate of the rest-to-rest quintic over distance ``D`` in time ``T``: ``1.875 D / T``."""
_NEWTON_ITERATIONS = 12
_MAX_BUMP = 1e3               # [rad] |c1|, |c2| beyond this: no plan at this duration
_NEWTON_TOLERANCE = 1e-9        # [rad, rad/s] on theta3(T) - theta3_d, dtheta3(T)
_MAX_LENGTHENINGS = 6
_PEAK_STRIDE = 5                # knots between two checks of the planned torque


class ApproachError(ControllerInputError):
    """No approach could be planned (the passive joint's swing cannot be planned away)."""


@dataclass(frozen=True)
class ApproachLimits:
    """How fast an approach may be.

    Attributes
    ----------
    min_time : float
        Shortest approach [s].
    max_rate : float
        Largest planned rate of an actuated joint [rad/s].
    torque_fraction : float
        Largest planned feedforward torque, as a fraction of each actuator's limit.
    steps : int
        RK4 steps of the passive joint's integration (and knots - 1 of the reference).
    """

    min_time: float = 1.0
    max_rate: float = 1.5
    torque_fraction: float = 0.5
    steps: int = 150


def approach_duration(theta0, theta_d, limits: ApproachLimits, actuated=(0, 1)) -> float:
    """``T = max(min_time, 1.875 D / max_rate)`` [s], ``D = max_j |θ_d,j − θ_0,j|`` over the
    actuated joints [rad]."""
    d = max(abs(float(theta_d[j]) - float(theta0[j])) for j in actuated)
    return max(limits.min_time, QUINTIC_PEAK_RATE * d / limits.max_rate)


def _quintic(p0: float, v0: float, p1: float, T: float):
    """Coefficients ``a0..a5`` of ``p(t)``: ``p(0) = p0, p'(0) = v0, p''(0) = 0``, rest at ``p1``
    at ``T``."""
    d = p1 - p0 - v0 * T
    a3 = (10.0 * d + 4.0 * v0 * T) / T ** 3
    a4 = (-15.0 * d - 7.0 * v0 * T) / T ** 4
    a5 = (6.0 * d + 3.0 * v0 * T) / T ** 5
    return (p0, v0, 0.0, a3, a4, a5)


def _poly(a, t: float) -> Tuple[float, float, float]:
    """Value, first and second derivative of ``sum a_k t^k`` at ``t``."""
    a0, a1, a2, a3, a4, a5 = a
    p = a0 + t * (a1 + t * (a2 + t * (a3 + t * (a4 + t * a5))))
    v = a1 + t * (2 * a2 + t * (3 * a3 + t * (4 * a4 + t * 5 * a5)))
    acc = 2 * a2 + t * (6 * a3 + t * (12 * a4 + t * 20 * a5))
    return p, v, acc


def _bumps(s: float, T: float):
    """``s³(1-s)³`` and ``s⁴(1-s)³`` with their first two time derivatives (``s = t/T``)."""
    u = 1.0 - s
    b1 = (s ** 3 * u ** 3, (3 * s ** 2 * u ** 3 - 3 * s ** 3 * u ** 2) / T,
          (6 * s * u ** 3 - 18 * s ** 2 * u ** 2 + 6 * s ** 3 * u) / T ** 2)
    b2 = (s ** 4 * u ** 3, (4 * s ** 3 * u ** 3 - 3 * s ** 4 * u ** 2) / T,
          (12 * s ** 2 * u ** 3 - 24 * s ** 3 * u ** 2 + 6 * s ** 4 * u) / T ** 2)
    return b1, b2


class _Joint1:
    """``θ1(t) = q1(t) + c1 b1 + c2 b2`` (module docstring) on the RK4 grid ``t = j h / 2``.

    The quintic and the two bumps (value, rate, acceleration) are tabulated once per duration;
    a choice of ``(c1, c2)`` is then a linear combination of the tables.
    """

    def __init__(self, quintic, T: float, steps: int):
        self.quintic, self.T, self.steps = quintic, T, steps
        grid = [j * T / (2 * steps) for j in range(2 * steps + 1)]
        self._q = [_poly(quintic, t) for t in grid]
        self._b = [_bumps(min(t / T, 1.0), T) for t in grid]

    def table(self, c: Tuple[float, float]):
        """``[(θ1, θ̇1, θ̈1)]`` at every half step for the bump weights ``c``."""
        c1, c2 = c
        return [(p + c1 * b1[0] + c2 * b2[0], v + c1 * b1[1] + c2 * b2[1],
                 a + c1 * b1[2] + c2 * b2[2]) for (p, v, a), (b1, b2) in zip(self._q, self._b)]

    def at(self, t: float, c: Tuple[float, float]):
        """``(θ1, θ̇1, θ̈1)`` at any ``t`` in ``[0, T]``."""
        p, v, a = _poly(self.quintic, t)
        b1, b2 = _bumps(min(max(t / self.T, 0.0), 1.0), self.T)
        c1, c2 = c
        return p + c1 * b1[0] + c2 * b2[0], v + c1 * b1[1] + c2 * b2[1], a + c1 * b1[2] + c2 * b2[2]


def _integrate_passive(k, table, t3: float, w3: float, T: float, steps: int,
                       record: bool = False):
    """RK4 of ``(θ3, θ̇3)`` along joint 1's ``table`` (half steps) over ``[0, T]``; with
    ``record`` the state at every knot."""
    _p1, _a2, _a3, _h2, h3, _d2, d3, _g1, _g2, g3, _b1, _b2, b3 = k
    cos, sin = math.cos, math.sin
    h = T / steps
    hh = 0.5 * h
    out = [(t3, w3)] if record else None

    def acc(s, x, w):
        t1, w1, a1 = s
        return -((d3 + h3 * cos(x)) * a1 + h3 * sin(x) * w1 * w1 - g3 * cos(t1 + x)
                 + b3 * w) / d3

    for i in range(steps):
        s0, s1, s2 = table[2 * i], table[2 * i + 1], table[2 * i + 2]
        k1w = acc(s0, t3, w3)
        k2t = w3 + hh * k1w
        k2w = acc(s1, t3 + hh * w3, k2t)
        k3t = w3 + hh * k2w
        k3w = acc(s1, t3 + hh * k2t, k3t)
        k4t = w3 + h * k3w
        k4w = acc(s2, t3 + h * k3t, k4t)
        t3 += h * (w3 + 2 * k2t + 2 * k3t + k4t) / 6.0
        w3 += h * (k1w + 2 * k2w + 2 * k3w + k4w) / 6.0
        if record:
            out.append((t3, w3))
    return (t3, w3) if not record else out


def _passive_acceleration(k, t1, w1, a1, t3, w3) -> float:
    """``θ̈3`` of the passive row (module docstring) with the model constants ``k``."""
    _p1, _a2, _a3, _h2, h3, _d2, d3, _g1, _g2, g3, _b1, _b2, b3 = k
    m13 = d3 + h3 * math.cos(t3)
    return -(m13 * a1 + h3 * math.sin(t3) * w1 * w1 - g3 * math.cos(t1 + t3) + b3 * w3) / d3


def _solve_bumps(k, joint1: _Joint1, x0, theta3_d: float):
    r"""``(c1, c2)`` with ``θ3(T) = θ3_d``, ``θ̇3(T) = 0``, or None when not found.

    Broyden's method: the finite-difference Jacobian at ``c = 0``, then rank-one updates
    :math:`J \leftarrow J + (\Delta r - J \Delta c) \Delta c^T / \Delta c^T \Delta c` (one
    integration per iteration; superlinear, about 7 iterations on the paper's steps).
    """
    T, steps = joint1.T, joint1.steps

    def residual(cv):
        t3, w3 = _integrate_passive(k, joint1.table((cv[0], cv[1])), x0[4], x0[5], T, steps)
        return np.array((t3 - theta3_d, w3))

    c = np.zeros(2)
    r = residual(c)
    delta = 1e-3
    J = np.column_stack([(residual(c + delta * e) - r) / delta for e in np.eye(2)])
    for _ in range(_NEWTON_ITERATIONS):
        if np.max(np.abs(r)) <= _NEWTON_TOLERANCE:
            return float(c[0]), float(c[1])
        try:
            dc = -np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            return None
        c = c + dc
        if not np.all(np.isfinite(c)) or np.max(np.abs(c)) > _MAX_BUMP:
            return None
        r_new = residual(c)
        J = J + np.outer(r_new - r - J @ dc, dc) / float(dc @ dc)
        r = r_new
    return (float(c[0]), float(c[1])) if np.max(np.abs(r)) <= _NEWTON_TOLERANCE else None


def _reference(k, joint1: _Joint1, q2, c, x0, params: RobotParams):
    """The planned motion as a :class:`ReferenceTrajectory` on ``[0, T]`` with the model's
    inverse dynamics as feedforward."""
    T, steps = joint1.T, joint1.steps
    passive = _integrate_passive(k, joint1.table(c), x0[4], x0[5], T, steps, record=True)
    times = np.linspace(0.0, T, steps + 1)
    states = np.empty((steps + 1, 6))
    accelerations = np.empty((steps + 1, 3))
    for i, t in enumerate(times.tolist()):
        t1, w1, a1 = joint1.at(t, c)
        t2, w2, a2 = _poly(q2, t)
        t3, w3 = passive[i]
        states[i] = (t1, w1, t2, w2, t3, w3)
        accelerations[i] = (a1, a2, _passive_acceleration(k, t1, w1, a1, t3, w3))
    return ReferenceTrajectory(times, states, accelerations=accelerations, params=params)


def plan_approach(x0, theta_d, params: RobotParams, limits: ApproachLimits,
                  torque_limits, duration: Optional[float] = None) -> ReferenceTrajectory:
    """The rest-to-rest approach from state ``x0`` to the setpoint ``theta_d`` (module docstring).

    Parameters
    ----------
    x0 : array_like (6,)
        Current state ``[th1, dth1, th2, dth2, th3, dth3]`` [rad, rad/s] (the reference's start).
    theta_d : array_like (3,)
        Setpoint [rad], a passive equilibrium (``θ1 + θ3 = π/2``).
    params : RobotParams
        The paper's robot model (the controller's).
    limits : ApproachLimits
    torque_limits : (2,) float
        ``|T1|, |T2|`` limits [N m].
    duration : float, optional
        ``T`` [s]; None: :func:`approach_duration`, lengthened as the module docstring says.

    Returns
    -------
    ReferenceTrajectory
        Times from 0 to ``T`` (shift it to the start time), states and accelerations at the knots,
        feedforward from the inverse dynamics of ``params``.

    Raises
    ------
    ApproachError
        No duration up to ``2^(_MAX_LENGTHENINGS/2)`` times the first gives a plannable swing.
    """
    x0 = [float(v) for v in np.asarray(x0, dtype=float).reshape(-1)]
    th = [float(v) for v in np.asarray(theta_d, dtype=float).reshape(-1)]
    if len(x0) != 6 or len(th) != 3 or params.robot != 'paper':
        raise ApproachError('approach shaping plans the paper robot only (6 states, 3 joints)')
    k = params._dyn
    T = approach_duration(x0[0::2], th, limits) if duration is None else float(duration)
    umax = np.asarray(torque_limits, dtype=float) * limits.torque_fraction
    for _ in range(_MAX_LENGTHENINGS + 1):
        joint1 = _Joint1(_quintic(x0[0], x0[1], th[0], T), T, limits.steps)
        q2 = _quintic(x0[2], x0[3], th[1], T)
        c = _solve_bumps(k, joint1, x0, th[2])
        if c is None:
            T *= math.sqrt(2.0)
            continue
        reference = _reference(k, joint1, q2, c, x0, params)
        peak = np.max(np.abs([reference.sample(t)[1]
                              for t in reference.times.tolist()[::_PEAK_STRIDE]]), axis=0)
        excess = float(np.max(peak / umax))
        if excess <= 1.0 or duration is not None:
            return reference
        T *= math.sqrt(min(excess, 2.0))
    raise ApproachError(f'no approach to {th} planned from {x0} within {T:.3g} s')
