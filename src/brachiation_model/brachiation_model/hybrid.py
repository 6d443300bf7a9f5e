r"""Hybrid brachiation: which gripper holds, the hand-over map and the catching impact.

The robot has two grippers: **A** at the pivot of the paper's link 1 and **B** at the tip of link
2. The model of :mod:`brachiation_model.dynamics` always describes the robot *hanging from one
gripper*: its link 1 is the link attached to the holding gripper, the tip of its link 2 is the
free gripper. When the robot hangs from B instead of A the same model holds with the physical
links 1 and 2 exchanged (:func:`swapped_params`) and the angles and rates transformed
(:func:`handover_state`, derived below and in ``docs/model.md``).

Hand-over (hanging from A → hanging from B). With the absolute link directions
:math:`\varphi_1 = \theta_1`, :math:`\varphi_2 = \theta_1 + \theta_2`,
:math:`\varphi_3 = \theta_1 + \theta_3` (from the horizontal, positive downward), the new link 1
runs from B to the elbow E, i.e. along :math:`\varphi_2 + \pi`; the new link 2 runs from E to A,
along :math:`\varphi_1 + \pi`; link 3 keeps its direction :math:`\varphi_3`. Hence

.. math::
    \theta_1' = \theta_1 + \theta_2 + \pi, \qquad \theta_2' = -\theta_2, \qquad
    \theta_3' = \theta_3 - \theta_2 - \pi,

    \dot\theta_1' = \dot\theta_1 + \dot\theta_2, \qquad \dot\theta_2' = -\dot\theta_2, \qquad
    \dot\theta_3' = \dot\theta_3 - \dot\theta_2,

angles wrapped to :math:`[-\pi, \pi)` (:func:`~brachiation_model.angles.wrap_angle`). The map is
an involution (applied twice it is the identity) and an isometry of the configuration: every point of the robot keeps its world position and
velocity, so the kinetic energy is unchanged (tested).

Catch (rigid inelastic impact at the free gripper). The generalised momentum changes only by the
bar's impulse :math:`\lambda \in \mathbb{R}^2` at the catching gripper, after which the gripper is
at rest:

.. math::
    M(\theta)\,(\dot\theta^+ - \dot\theta^-) = J_B(\theta)^T \lambda, \qquad
    J_B(\theta)\,\dot\theta^+ = 0,

with :math:`J_B = \partial p_B / \partial\theta` the free gripper's Jacobian. Solved as one
saddle-point system; the kinetic energy lost
:math:`\tfrac12 \dot\theta^{-T} M \dot\theta^- - \tfrac12 \dot\theta^{+T} M \dot\theta^+ \ge 0`
is returned. With both grippers holding, links 1 and 2 form a rigid triangle with the bars (for
``|AB| < l1 + l2``), so only the passive link 3 moves, a damped pendulum about E
(:func:`double_support_step`).

Imports only numpy.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .angles import wrap_angle
from .dynamics import _floats, kinetic_energy, mass_matrix
from .errors import ModelInputError
from .kinematics import link_points
from .params import RobotParams

__all__ = ['GRIPPERS', 'Contact', 'swapped_params', 'params_holding',
           'handover_state', 'HANDOVER_JACOBIAN', 'handover_covariance', 'handover_setpoint',
           'free_gripper_jacobian', 'free_gripper_velocity',
           'gripper_positions', 'impact_state', 'double_support_step',
           'double_support_configuration', 'other_gripper']

GRIPPERS = ('A', 'B')
"""Physical grippers: A at the pivot of the paper's link 1, B at the tip of its link 2."""


def other_gripper(gripper: str) -> str:
    """The gripper that is not ``gripper`` ('A' <-> 'B').

    Raises
    ------
    ModelInputError
        If ``gripper`` is not 'A' or 'B'.
    """
    if gripper not in GRIPPERS:
        raise ModelInputError(f"gripper must be 'A' or 'B', got {gripper!r}")
    return 'B' if gripper == 'A' else 'A'


@dataclass(frozen=True)
class Contact:
    """One gripper holding one bar.

    Attributes
    ----------
    gripper : str
        'A' or 'B': the physical gripper.
    bar : int
        Index of the bar it holds (into the simulator's ``bars``).
    pivot : tuple of 2 float
        World position ``(x, y)`` of that bar [m]: the model's pivot while this gripper is the
        one the model hangs from.
    """

    gripper: str
    bar: int
    pivot: tuple

    def __post_init__(self) -> None:
        """Check the gripper name and coerce the pivot to a float pair."""
        other_gripper(self.gripper)
        object.__setattr__(self, 'pivot', (float(self.pivot[0]), float(self.pivot[1])))


def swapped_params(params: RobotParams) -> RobotParams:
    """The model of the robot hanging from gripper B: links 1 and 2 exchanged.

    ``m1 <-> m2``, ``l1 <-> l2``, ``I1 <-> I2``. Friction and torque limits are properties of the
    *joints*, not of the links: model joint 1 is always the wrist of the holding gripper (the two
    wrists are taken as identical) and joint 2 always the elbow, so ``b1, b2, b3`` and
    ``torque_limits`` are kept. (``b3`` acts on link 3's rate relative to the model's link 1,
    i.e. relative to the holding link, the same approximation in both frames.) Applied twice it
    returns parameters equal to ``params``.

    Raises
    ------
    ModelParameterError
        If the swapped lengths break ``l3 <= l1, l2`` (they cannot: the constraint is symmetric).
    """
    return dataclasses.replace(params, m1=params.m2, m2=params.m1, l1=params.l2, l2=params.l1,
                               I1=params.I2, I2=params.I1)


def params_holding(gripper: str, params: RobotParams) -> RobotParams:
    """The model parameters while ``gripper`` holds: ``params`` for 'A', swapped for 'B'."""
    return params if other_gripper(gripper) == 'B' else swapped_params(params)


def handover_state(x, params: Optional[RobotParams] = None) -> np.ndarray:
    r"""The state in the frame of the other gripper (the hand-over map, see the module docstring).

    :math:`\theta' = (\theta_1+\theta_2+\pi,\ -\theta_2,\ \theta_3-\theta_2-\pi)` (wrapped to
    :math:`[-\pi, \pi)`), :math:`\dot\theta' = (\dot\theta_1+\dot\theta_2,\ -\dot\theta_2,\
    \dot\theta_3-\dot\theta_2)`. Valid in both directions (A → B and B → A); use it with
    :func:`swapped_params` of the parameters the state was in.

    Parameters
    ----------
    x : array_like, shape (6,)
        ``[th1, dth1, th2, dth2, th3, dth3]`` [rad, rad/s] hanging from one gripper.
    params : RobotParams, optional
        Unused: the map is purely kinematic (lengths enter only the positions, which it keeps);
        accepted for a uniform signature with :func:`impact_state`.

    Returns
    -------
    ndarray, shape (6,)
        The same configuration and velocities, hanging from the other gripper.
    """
    t1, w1, t2, w2, t3, w3 = _floats(x)
    return np.array((wrap_angle(t1 + t2 + math.pi), w1 + w2, wrap_angle(-t2), -w2,
                     wrap_angle(t3 - t2 - math.pi), w3 - w2))


HANDOVER_JACOBIAN = np.array((
    (1.0, 0.0, 1.0, 0.0, 0.0, 0.0),     # th1' = th1 + th2 + pi
    (0.0, 1.0, 0.0, 1.0, 0.0, 0.0),     # dth1' = dth1 + dth2
    (0.0, 0.0, -1.0, 0.0, 0.0, 0.0),    # th2' = -th2
    (0.0, 0.0, 0.0, -1.0, 0.0, 0.0),    # dth2' = -dth2
    (0.0, 0.0, -1.0, 0.0, 1.0, 0.0),    # th3' = th3 - th2 - pi
    (0.0, 0.0, 0.0, -1.0, 0.0, 1.0),    # dth3' = dth3 - dth2
))
r"""Jacobian :math:`J = \partial x'/\partial x` of :func:`handover_state` (affine up to the angle
wrap, so constant); an involution like the map, ``J @ J = I`` (tested against the map)."""
HANDOVER_JACOBIAN.setflags(write=False)


def handover_covariance(P) -> np.ndarray:
    r"""A covariance of the state carried through the hand-over: :math:`J P J^T` (6, 6)."""
    J = HANDOVER_JACOBIAN
    return J @ np.asarray(P, dtype=float) @ J.T


def handover_setpoint(theta) -> np.ndarray:
    """A rest target ``[th1, th2, th3]`` [rad] in the other gripper's frame (the same pose).

    The angle part of :func:`handover_state` at zero rates: the controller's target across a
    hand-over (rates of a rest pose stay zero).
    """
    th = _floats(theta)
    return handover_state((th[0], 0.0, th[1], 0.0, th[2], 0.0))[0::2]


def free_gripper_jacobian(theta, params: RobotParams) -> np.ndarray:
    r""":math:`J_B = \partial p_B/\partial\theta`, shape ``(2, 3)`` [m/rad].

    :math:`p_B = P + l_1(\cos\theta_1, -\sin\theta_1) + l_2(\cos\theta_{12}, -\sin\theta_{12})`,
    :math:`\theta_{12} = \theta_1+\theta_2`, so column 1 is
    :math:`(-l_1 s_1 - l_2 s_{12},\ -l_1 c_1 - l_2 c_{12})`, column 2
    :math:`(-l_2 s_{12},\ -l_2 c_{12})` and column 3 zero (link 3 does not carry the gripper).
    """
    t1, t2, _t3 = _floats(theta)
    s1, c1 = math.sin(t1), math.cos(t1)
    s12, c12 = math.sin(t1 + t2), math.cos(t1 + t2)
    l1, l2 = params.l1, params.l2
    return np.array(((-l1 * s1 - l2 * s12, -l2 * s12, 0.0),
                     (-l1 * c1 - l2 * c12, -l2 * c12, 0.0)))


def free_gripper_velocity(x, params: RobotParams) -> np.ndarray:
    """Velocity ``J_B(theta) theta_dot`` of the free gripper (tip of link 2), shape ``(2,)`` [m/s]."""
    x = np.asarray(x, dtype=float)
    return free_gripper_jacobian(x[0::2], params) @ x[1::2]


def gripper_positions(x, params: RobotParams, pivot_xy=(0.0, None)) -> np.ndarray:
    """World positions of the holding gripper (row 0) and the free gripper (row 1) [m].

    Parameters
    ----------
    x : array_like, shape (6,) or (N, 6)
        States hanging from the gripper at ``pivot_xy``.
    params : RobotParams
        The model of the holding frame (:func:`params_holding`).
    pivot_xy : pair of float
        World position of the holding gripper's bar; ``y = None`` means the model's own frame,
        ``(0, H)`` with ``H = l1 + l2``.

    Returns
    -------
    ndarray, shape (2, 2) or (N, 2, 2)
    """
    x = np.asarray(x, dtype=float)
    pivot = (pivot_xy[0], params.l1 + params.l2 if pivot_xy[1] is None else pivot_xy[1])
    return link_points(x[..., 0::2], params, pivot)[..., 0::2, :]    # rows pivot, gripper


def impact_state(x, params: RobotParams) -> tuple:
    r"""The rigid inelastic catch at the free gripper: ``(x_plus, energy_lost_j)``.

    Solves :math:`\begin{pmatrix} M & -J_B^T \\ J_B & 0 \end{pmatrix}
    \begin{pmatrix}\dot\theta^+\\ \lambda\end{pmatrix} =
    \begin{pmatrix} M\dot\theta^- \\ 0\end{pmatrix}`; the angles are unchanged.

    Parameters
    ----------
    x : array_like, shape (6,)
        The state just before the catch (hanging from the other gripper).
    params : RobotParams
        The model of that frame.

    Returns
    -------
    x_plus : ndarray, shape (6,)
        The state just after: the free gripper's velocity ``J_B theta_dot+`` is zero, so (for
        ``|AB| < l1 + l2``) ``dth1+ = dth2+ = 0`` and only link 3 keeps moving.
    energy_lost_j : float
        Kinetic energy dissipated by the impact [J], ``>= 0``.

    Raises
    ------
    ModelInputError
        If ``J_B`` is rank deficient (links 1 and 2 aligned: the bar at full reach), where the
        impulse is not unique.
    """
    x = np.asarray(x, dtype=float)
    theta, rates = x[0::2], x[1::2]
    mass = mass_matrix(theta, params)
    jac = free_gripper_jacobian(theta, params)
    if abs(math.sin(theta[1])) < 1e-9:
        raise ModelInputError(f'impact at a singular configuration (th2 = {theta[1]!r}): links 1 '
                              'and 2 aligned')
    kkt = np.zeros((5, 5))
    kkt[:3, :3] = mass
    kkt[:3, 3:] = -jac.T
    kkt[3:, :3] = jac
    rhs = np.concatenate((mass @ rates, np.zeros(2)))
    rates_plus = np.linalg.solve(kkt, rhs)[:3]
    x_plus = x.copy()
    x_plus[1::2] = rates_plus
    lost = kinetic_energy(x, params) - kinetic_energy(x_plus, params)
    return x_plus, max(float(lost), 0.0)


def _pendulum_accel(params: RobotParams, theta1: float, theta3: float, rate3: float) -> float:
    # Row 3 of M q'' + C + G + F = S u with q1'' = q2'' = 0 and dth1 = 0: C3 vanishes.
    d3, g3, b3 = params._dyn[6], params._dyn[9], params._dyn[12]
    return (g3 * math.cos(theta1 + theta3) - b3 * rate3) / d3


def double_support_step(x, dt: float, params: RobotParams, substeps: int = 1) -> np.ndarray:
    r"""Advance ``dt`` [s] with both grippers holding: links 1, 2 fixed, link 3 a damped pendulum.

    :math:`\ddot\theta_3 = -(G_3 + b_3\dot\theta_3)/M_{33}`, :math:`G_3 = -m_3 g l_3/2
    \cos(\theta_1+\theta_3)`, by RK4 with ``substeps`` sub-steps; the actuators' torques go into
    the bars. Returns the new state with ``dth1 = dth2 = 0``.
    """
    t1, _w1, t2, _w2, t3, w3 = _floats(x)
    h = dt / substeps
    for _ in range(substeps):
        k1v, k1a = w3, _pendulum_accel(params, t1, t3, w3)
        k2v = w3 + 0.5 * h * k1a
        k2a = _pendulum_accel(params, t1, t3 + 0.5 * h * k1v, k2v)
        k3v = w3 + 0.5 * h * k2a
        k3a = _pendulum_accel(params, t1, t3 + 0.5 * h * k2v, k3v)
        k4v = w3 + h * k3a
        k4a = _pendulum_accel(params, t1, t3 + h * k3v, k4v)
        t3 += h / 6.0 * (k1v + 2.0 * (k2v + k3v) + k4v)
        w3 += h / 6.0 * (k1a + 2.0 * (k2a + k3a) + k4a)
    return np.array((t1, 0.0, t2, 0.0, t3, w3))


def double_support_configuration(offset_xy, params: RobotParams, elbow_down: bool = True):
    r"""Angles ``(th1, th2)`` that put the free gripper at ``offset_xy`` from the pivot [rad].

    Two-link inverse kinematics of :math:`p_B - P = l_1(c_1, -s_1) + l_2(c_{12}, -s_{12})`
    (world ``y`` up, angles positive downward). ``elbow_down`` picks the elbow E below the line
    from the pivot to the gripper.

    Raises
    ------
    ModelInputError
        If the offset is out of reach, ``|offset| > l1 + l2`` or ``< |l1 - l2|``.
    """
    dx, dy = float(offset_xy[0]), float(offset_xy[1])
    l1, l2 = params.l1, params.l2
    reach = math.hypot(dx, dy)
    if not abs(l1 - l2) <= reach <= l1 + l2:
        raise ModelInputError(f'offset {offset_xy!r} out of reach ({abs(l1 - l2)}..{l1 + l2} m)')
    # In the "down-positive" frame (x, -y) the chain is a standard planar 2-link arm.
    yd = -dy
    cos_q2 = (reach * reach - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    q2 = math.acos(max(-1.0, min(1.0, cos_q2)))
    # Elbow below the pivot-gripper line means a positive (downward) bend of link 1 relative to
    # the line, i.e. link 2 turns back up: th2 < 0 for a gripper to the right.
    sign = -1.0 if elbow_down else 1.0
    if dx < 0.0:
        sign = -sign
    q2 *= sign
    q1 = math.atan2(yd, dx) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    return wrap_angle(q1), wrap_angle(q2)
