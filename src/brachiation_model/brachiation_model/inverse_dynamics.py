r"""Inverse dynamics of the underactuated robot along a motion: the torques and the passive joint.

With :math:`M(\theta)\ddot\theta + C(\theta,\dot\theta) + G(\theta) + F_v(\dot\theta) = S u`,
:math:`S u = [T_1, T_2, 0]^T`, a motion can prescribe only the actuated accelerations
:math:`a = (\ddot\theta_1, \ddot\theta_2)`; the third row has no torque and is a constraint:

.. math:: M_{31} a_1 + M_{32} a_2 + M_{33}\ddot\theta_3 + C_3 + G_3 + b_3\dot\theta_3 = 0.

Since :math:`M_{32} = 0` (links 2 and 3 both hinge at the end of link 1),

.. math:: \ddot\theta_3 = -\frac{M_{31} a_1 + C_3 + G_3 + b_3\dot\theta_3}{M_{33}},

and the first two rows then give the torques that produce ``a`` with that passive acceleration:

.. math:: T_i = M_{i1} a_1 + M_{i2} a_2 + M_{i3}\ddot\theta_3 + C_i + G_i + b_i\dot\theta_i,
          \qquad i = 1, 2.

At ``(x, u)`` the forward model (:func:`~brachiation_model.dynamics.x_dot`) returns exactly
``(a_1, a_2, θ̈_3)`` (tested to 1e-9). Any reference ``θ3(t)`` that is not itself a solution of
the passive row is followed only approximately: ``θ̈3`` comes from the model, not from the
reference (no torque can make the passive joint do otherwise).

Core module: numpy only.
"""
from __future__ import annotations

import numpy as np

from .dynamics import coriolis, friction, gravity, mass_matrix
from .params import RobotParams

__all__ = ['underactuated_inverse_dynamics']


def underactuated_inverse_dynamics(x, actuated_accelerations, params: RobotParams):
    r"""Torques ``[T1, T2]`` and the joint accelerations at state ``x`` for given ``θ̈1, θ̈2``.

    Parameters
    ----------
    x : array_like, shape (6,)
        ``[th1, dth1, th2, dth2, th3, dth3]`` [rad, rad/s].
    actuated_accelerations : array_like, shape (2,)
        ``[ddth1, ddth2]`` [rad/s^2], prescribed.
    params : RobotParams

    Returns
    -------
    u : ndarray, shape (2,)
        ``[T1, T2]`` [N m] (module docstring).
    accelerations : ndarray, shape (3,)
        ``[ddth1, ddth2, ddth3]`` [rad/s^2]: the prescribed two and the passive one of the
        constraint.
    """
    xs = np.asarray(x, dtype=float)
    theta, theta_dot = xs[0::2], xs[1::2]
    a1, a2 = (float(v) for v in actuated_accelerations)
    M = mass_matrix(theta, params)
    bias = coriolis(theta, theta_dot, params) + gravity(theta, params) + friction(theta_dot,
                                                                                  params)
    a3 = -(M[2, 0] * a1 + M[2, 1] * a2 + bias[2]) / M[2, 2]   # M32 = 0, kept for clarity
    accelerations = np.array((a1, a2, a3))
    u = M[:2] @ accelerations + bias[:2]
    return u, accelerations
