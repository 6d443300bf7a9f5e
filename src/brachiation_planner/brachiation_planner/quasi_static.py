r"""Quasi-static swing: a path through passive equilibria, the baseline of the collocation planner.

The actuated angles move on a straight line in joint space (between principal angles, so the
elbow passes through straight) from the start pose to the pose that
puts the free gripper on the next bar (:func:`brachiation_model.hybrid.double_support_configuration`),
timed by the minimum-jerk profile :math:`s(\tau) = 10\tau^3 - 15\tau^4 + 6\tau^5`,
:math:`\tau = t/T`; the passive link is kept vertical, :math:`\theta_3 = \pi/2 - \theta_1`, so
every point of the path is an equilibrium of the passive joint (:math:`G_3 = 0`). The torques are
the actuated rows of the inverse dynamics along the path,
:math:`[T_1, T_2] = (M\ddot\theta + C + G + F_v)_{1,2}`; the passive row is violated only by the
path's accelerations, which vanish as ``T`` grows (quasi-static), see :func:`passive_residual`.
It is also the collocation planner's initial guess.
"""
from __future__ import annotations

import math

import numpy as np

from brachiation_model import coriolis, friction, gravity, mass_matrix
from brachiation_model.hybrid import double_support_configuration, wrap_angle

from .swing_plan import SwingPlan

__all__ = ['minimum_jerk', 'quasi_static_swing', 'inverse_dynamics', 'passive_residual']


def minimum_jerk(tau):
    """Minimum-jerk profile ``(s, ds/dtau, d2s/dtau2)`` at ``tau`` in [0, 1] (arrays)."""
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    s = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    ds = 30.0 * tau ** 2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


def inverse_dynamics(state, accel, params) -> np.ndarray:
    """Generalised forces ``M(th) th'' + C + G + F_v`` [N m] of a state and its accelerations.

    Rows 1, 2 are the actuator torques that produce ``accel``; row 3 is the passive joint's
    residual (zero iff ``accel`` is what the passive link does by itself).
    """
    theta, rates = state[0::2], state[1::2]
    return (mass_matrix(theta, params) @ accel + coriolis(theta, rates, params)
            + gravity(theta, params) + friction(rates, params))


def quasi_static_swing(theta_start, target_offset, params, duration: float = 6.0,
                       nodes: int = 61) -> SwingPlan:
    """Plan a swing through passive equilibria (see the module docstring).

    Parameters
    ----------
    theta_start : array_like, shape (3,) or (2,)
        Start angles [rad]; only ``th1, th2`` are used (link 3 starts vertical).
    target_offset : pair of float
        Bar position relative to the holding gripper's bar ``(dx, dy)`` [m].
    params : RobotParams
        Model of the holding frame.
    duration : float
        ``T`` [s], > 0.
    nodes : int
        Samples ``N >= 2`` (uniform in time).

    Returns
    -------
    SwingPlan
        States ``(N, 6)`` with ``th3 = pi/2 - th1``, torques ``(N, 2)`` from the inverse dynamics.

    Raises
    ------
    ValueError
        If ``duration <= 0``, ``nodes < 2``, or the target is out of reach.
    """
    if not duration > 0.0 or nodes < 2:
        raise ValueError(f'duration must be > 0 and nodes >= 2, got {duration!r}, {nodes!r}')
    start = np.array([wrap_angle(a) for a in np.asarray(theta_start, dtype=float)[:2]])
    end = np.array(double_support_configuration(target_offset, params))
    # Between principal angles (-pi, pi]: the elbow swings through straight (th2 = 0), below the
    # bars, and never folds link 2 back over the held bar (th2 = pi).
    delta = end - start
    times = np.linspace(0.0, duration, nodes)
    s, ds, dds = minimum_jerk(times / duration)
    angles = start[None, :] + s[:, None] * delta[None, :]
    rates = ds[:, None] * delta[None, :] / duration
    accels = dds[:, None] * delta[None, :] / duration ** 2
    states = np.zeros((nodes, 6))
    states[:, 0], states[:, 2] = angles[:, 0], angles[:, 1]
    states[:, 1], states[:, 3] = rates[:, 0], rates[:, 1]
    states[:, 4] = 0.5 * math.pi - angles[:, 0]
    states[:, 5] = -rates[:, 0]
    full_accel = np.stack((accels[:, 0], accels[:, 1], -accels[:, 0]), axis=1)
    torques = np.array([inverse_dynamics(x, a, params)[:2] for x, a in zip(states, full_accel)])
    return SwingPlan(times=times, states=states, torques=torques, method='quasi_static',
                     converged=True, max_defect=passive_residual_of(states, full_accel, params))


def passive_residual_of(states, accels, params) -> float:
    """Largest ``|row 3|`` of the inverse dynamics along a sampled path [N m]."""
    return float(max(abs(inverse_dynamics(x, a, params)[2]) for x, a in zip(states, accels)))


def passive_residual(plan: SwingPlan, params) -> float:
    """Largest passive-joint torque the plan would need [N m] (0 for an exact passive motion).

    The accelerations are central differences of the planned rates.
    """
    accels = np.gradient(plan.states[:, 1::2], plan.times, axis=0)
    return passive_residual_of(plan.states, accels, params)
