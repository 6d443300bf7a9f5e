r"""Forward kinematics of the planar 3-link robot for drawing: joint and gripper positions.

Same frame as :func:`brachiation_model.dynamics.com_positions` (``x`` right, ``y`` up, pivot at
``(0, H)``, ``H = l1 + l2``; angles from the horizontal, positive downward):

.. math::
    P &= (0, H), \\
    E &= P + l_1 (\cos\theta_1, -\sin\theta_1) \quad\text{(joints 2 and 3)}, \\
    G &= E + l_2 (\cos(\theta_1+\theta_2), -\sin(\theta_1+\theta_2))
        \quad\text{(free gripper, tip of link 2)}, \\
    T &= E + l_3 (\cos(\theta_1+\theta_3), -\sin(\theta_1+\theta_3)) \quad\text{(tip of link 3)}.

Vectorised over time: every function takes angles of shape ``(3,)`` or ``(N, 3)``. Imports only
numpy.
"""
from __future__ import annotations

import numpy as np

from .params import RobotParams

__all__ = ['POINT_NAMES', 'link_points', 'free_gripper_position', 'planar_to_world']

POINT_NAMES = ('pivot', 'elbow', 'gripper', 'tail')
"""Rows of :func:`link_points`: the grasping pivot (joint 1), the distal end of link 1 where
joints 2 and 3 are, the free gripper (tip of link 2) and the tip of link 3."""


def link_points(theta, params: RobotParams, pivot=None) -> np.ndarray:
    """Positions of :data:`POINT_NAMES` in the world plane [m]: the one forward kinematics.

    Parameters
    ----------
    theta : array_like, shape (3,) or (N, 3)
        Joint angles ``[th1, th2, th3]`` [rad] (``th2``, ``th3`` relative to link 1).
    params : RobotParams
        Link lengths ``l1, l2, l3`` [m] (of the holding frame, for the hybrid plant).
    pivot : pair of float, optional
        World ``(x, y)`` of the holding gripper's bar [m]; default the model's own ``(0, H)``,
        ``H = l1 + l2``.

    Returns
    -------
    ndarray, shape (4, 2) or (N, 4, 2)
        ``(x, y)`` of pivot, elbow, gripper and tail, in that order. The gripper is computed as
        ``P + (l1 u(th1) + l2 u(th1 + th2))`` (the contact physics of
        :func:`brachiation_model.hybrid.gripper_positions` uses exactly these numbers).
    """
    th = np.asarray(theta, dtype=float)
    t1, t2, t3 = th[..., 0], th[..., 1], th[..., 2]
    t12 = t1 + t2
    px, py = (0.0, params.l1 + params.l2) if pivot is None else (float(pivot[0]),
                                                                  float(pivot[1]))
    pivot = np.stack(np.broadcast_arrays(np.full_like(t1, px), np.full_like(t1, py)), axis=-1)
    elbow = pivot + params.l1 * np.stack((np.cos(t1), -np.sin(t1)), axis=-1)
    gripper = pivot + np.stack((params.l1 * np.cos(t1) + params.l2 * np.cos(t12),
                                -params.l1 * np.sin(t1) - params.l2 * np.sin(t12)), axis=-1)
    tail = elbow + params.l3 * np.stack((np.cos(t1 + t3), -np.sin(t1 + t3)), axis=-1)
    return np.stack((pivot, elbow, gripper, tail), axis=-2)


def free_gripper_position(theta, params: RobotParams) -> np.ndarray:
    """``(x, y)`` of the free gripper (tip of link 2) [m], shape ``(2,)`` or ``(N, 2)``."""
    return link_points(theta, params)[..., 2, :]


def planar_to_world(points) -> np.ndarray:
    """Model-plane ``(x, y)`` to the 3-D ROS frame ``world`` ``(x, 0, y)`` [m].

    ROS frames are z-up (REP 103), so the robot's plane is the world's x-z plane and every joint
    turns about the world's ``+y`` axis: a rotation by ``theta`` about ``+y`` maps ``+x`` to
    ``(cos theta, 0, -sin theta)``, which is the model's "positive downward" convention.
    """
    p = np.asarray(points, dtype=float)
    return np.stack((p[..., 0], np.zeros_like(p[..., 0]), p[..., 1]), axis=-1)
