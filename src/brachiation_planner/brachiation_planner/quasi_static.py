r"""Quasi-static swing: a path through passive equilibria, the baseline of the collocation planner.

The actuated angles move on a straight line in joint space (between principal angles, so the
elbow passes through straight) from the start pose to the pose that
puts the free gripper on the next bar (:func:`brachiation_model.hybrid.double_support_configuration`),
timed by the minimum-jerk profile :math:`s(\tau) = 10\tau^3 - 15\tau^4 + 6\tau^5`,
:math:`\tau = t/T`; the passive link is kept vertical, :math:`\theta_3 = \pi/2 - \theta_1`, so
every point of the path is an equilibrium of the passive joint (:math:`G_3 = 0`). The torques are
the underactuated inverse dynamics along the path
(:func:`~brachiation_model.inverse_dynamics.underactuated_inverse_dynamics`); the passive link
follows the vertical only as well as the path's accelerations allow, which vanish as ``T`` grows
(quasi-static): :func:`passive_residual` is the torque the passive joint would need.
It is also the collocation planner's initial guess.
"""
from __future__ import annotations

import math

import numpy as np

from brachiation_model.inverse_dynamics import underactuated_inverse_dynamics
from brachiation_model.angles import wrap_angle
from brachiation_model.hybrid import double_support_configuration

from .swing_plan import SwingPlan, minimum_jerk

__all__ = ['quasi_static_swing', 'passive_residual', 'passive_residual_of']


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
    torques = np.array([underactuated_inverse_dynamics(x, a, params)[0]
                        for x, a in zip(states, accels)])
    path_accel = np.stack((accels[:, 0], accels[:, 1], -accels[:, 0]), axis=1)
    return SwingPlan(times=times, states=states, torques=torques, method='quasi_static',
                     converged=True, max_defect=passive_residual_of(states, path_accel, params))


def passive_residual_of(states, accels, params) -> float:
    """Largest passive-joint torque a sampled path needs, ``max |M33 (a3 - a3_free)|`` [N m].

    ``a3`` is the path's passive acceleration, ``a3_free`` what the passive joint does by itself
    with the path's actuated accelerations (:func:`underactuated_inverse_dynamics`).
    """
    m33 = params._dyn[6]
    return float(max(abs(m33 * (a[2] - underactuated_inverse_dynamics(x, a[:2], params)[1][2]))
                     for x, a in zip(states, accels)))


def passive_residual(plan: SwingPlan, params) -> float:
    """Largest passive-joint torque the plan would need [N m] (0 for an exact passive motion).

    The accelerations are central differences of the planned rates.
    """
    accels = np.gradient(plan.states[:, 1::2], plan.times, axis=0)
    return passive_residual_of(plan.states, accels, params)
