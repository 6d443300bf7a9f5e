r"""Equations of motion of the 3-link underactuated brachiation robot, and their exact Jacobians.

Model (paper eq. 1, 5; derivation in ``docs/model.md``):

.. math:: M(\theta)\ddot\theta + C(\theta,\dot\theta) + G(\theta) + F_v(\dot\theta) = S u,
          \qquad S = \begin{pmatrix}1&0\\0&1\\0&0\end{pmatrix},

with angles measured from the horizontal, positive downward (link 1 from the pivot; links 2 and
3 relative to link 1, both hinged at the distal end of link 1), state
``x = [th1, dth1, th2, dth2, th3, dth3]`` and input ``u = [T1, T2]`` (joint 3 is passive).

Hot path
--------
:func:`x_dot`, :func:`linearize` and :func:`~brachiation_model.integration.rk4_step` run every
controller tick, so they do no input validation, work in plain Python floats (``math.sin``/``cos``)
and solve with ``M`` by exploiting ``M23 = M32 = 0``: with ``k2 = M12/M22``, ``k3 = M13/M33``
and the Schur complement ``s = M11 - k2 M12 - k3 M13 > 0``,

.. math:: \ddot\theta_1 = (r_1 - k_2 r_2 - k_3 r_3)/s, \quad
          \ddot\theta_2 = (r_2 - M_{12}\ddot\theta_1)/M_{22}, \quad
          \ddot\theta_3 = (r_3 - M_{13}\ddot\theta_1)/M_{33}.

They accept numpy arrays or flat sequences of floats and return new numpy arrays. Callers at the
edges of the system (ROS callbacks, YAML scenarios) should run :func:`validate_state` /
:func:`validate_input` once on untrusted data.

Other robots
------------
Every function taking ``params`` serves any robot: for ``params.robot != 'paper'`` it returns
the generic model's term (:attr:`RobotParams.tree`, a
:class:`~brachiation_model.planar_tree.PlanarTree`: state ``2N``, input ``M``); the paper's robot
keeps the hand-derived code below (one string comparison more per call).
"""

from __future__ import annotations

from math import cos, sin

import numpy as np

from . import kernels as _kernels
from .errors import ModelInputError
from .params import PAPER, RobotParams

__all__ = [
    'STATE_DIM', 'INPUT_DIM', 'JOINT_NAMES', 'ANGLE_INDICES', 'RATE_INDICES',
    'validate_state', 'validate_input',
    'mass_matrix', 'coriolis', 'gravity', 'friction', 'f_g', 'x_dot', 'linearize',
    'equilibrium_torque', 'passive_joint_residual', 'is_passive_equilibrium',
    'com_positions', 'kinetic_energy', 'potential_energy', 'energy',
]

STATE_DIM = 6
"""Length of the state ``x = [th1, dth1, th2, dth2, th3, dth3]`` (rad, rad/s)."""
INPUT_DIM = 2
"""Length of the input ``u = [T1, T2]`` (N m); joint 3 is passive."""
JOINT_NAMES = ('joint1', 'joint2', 'joint3')
"""Joint names, in state order (as published in ``sensor_msgs/JointState``)."""
ANGLE_INDICES = (0, 2, 4)
"""Indices of the joint angles in the state vector."""
RATE_INDICES = (1, 3, 5)
"""Indices of the joint rates in the state vector."""


# ---------------------------------------------------------------------------------- validation
def _validate_vector(v, n: int, name: str) -> np.ndarray:
    try:
        arr = np.array(v, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ModelInputError(f'{name} must be a numeric vector of length {n}: {exc}') from None
    if arr.shape != (n,):
        raise ModelInputError(f'{name} must have shape ({n},), got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ModelInputError(f'{name} must be finite, got {arr.tolist()}')
    return arr


def validate_state(x, name: str = 'x', params: RobotParams = None) -> np.ndarray:
    """Check a state vector and return it as a new float array of shape ``(2N,)``.

    ``2N = params.state_dim`` (6 without ``params``: the paper's robot).

    Raises
    ------
    ModelInputError
        If ``x`` is not numeric, does not have shape ``(2N,)``, or has non-finite entries.
    """
    return _validate_vector(x, STATE_DIM if params is None else params.state_dim, name)


def validate_input(u, name: str = 'u', params: RobotParams = None) -> np.ndarray:
    """Check an input vector and return it as a new float array of shape ``(M,)``.

    ``M = params.input_dim`` (2, ``[T1, T2]``, without ``params``: the paper's robot).

    Raises
    ------
    ModelInputError
        If ``u`` is not numeric, does not have shape ``(M,)``, or has non-finite entries.
    """
    return _validate_vector(u, INPUT_DIM if params is None else params.input_dim, name)


def _floats(v):
    """Return ``v`` as something that unpacks into Python floats quickly."""
    if type(v) is np.ndarray:
        return v.tolist()
    return v


# ------------------------------------------------------------------------------ model terms
def mass_matrix(theta, params: RobotParams) -> np.ndarray:
    r"""Inertia matrix :math:`M(\theta)` (3x3, symmetric positive definite) [kg m^2].

    ``M11 = m1 l1^2/4 + I1 + m2 (l1^2 + l2^2/4 + l1 l2 cos th2) + I2
    + m3 (l1^2 + l3^2/4 + l1 l3 cos th3) + I3``,
    ``M12 = m2 (l2^2/4 + l1 l2 cos(th2)/2) + I2``, ``M13 = m3 (l3^2/4 + l1 l3 cos(th3)/2) + I3``,
    ``M22 = m2 l2^2/4 + I2``, ``M33 = m3 l3^2/4 + I3``, ``M23 = 0``.
    """
    if params.robot != PAPER:
        return params.tree.mass_matrix(theta)
    _t1, t2, t3 = _floats(theta)
    p1, a2, a3, h2, h3, d2, d3 = params._dyn[:7]
    c2, c3 = cos(t2), cos(t3)
    m12 = d2 + h2 * c2
    m13 = d3 + h3 * c3
    return np.array(((p1 + a2 * c2 + a3 * c3, m12, m13), (m12, d2, 0.0), (m13, 0.0, d3)))


def coriolis(theta, theta_dot, params: RobotParams) -> np.ndarray:
    r"""Coriolis and centrifugal torques :math:`C(\theta, \dot\theta)` (3,) [N m].

    ``C1 = -m2 l1 l2 sin(th2) dth2 (dth1 + dth2/2) - m3 l1 l3 sin(th3) dth3 (dth1 + dth3/2)``,
    ``C2 = m2 l1 l2 sin(th2) dth1^2 / 2``, ``C3 = m3 l1 l3 sin(th3) dth1^2 / 2``.
    """
    if params.robot != PAPER:
        return params.tree.coriolis(theta, theta_dot)
    _t1, t2, t3 = _floats(theta)
    w1, w2, w3 = _floats(theta_dot)
    _p1, a2, a3, h2, h3 = params._dyn[:5]
    s2, s3 = sin(t2), sin(t3)
    return np.array((-a2 * s2 * w2 * (w1 + 0.5 * w2) - a3 * s3 * w3 * (w1 + 0.5 * w3),
                     h2 * s2 * w1 * w1, h3 * s3 * w1 * w1))


def gravity(theta, params: RobotParams) -> np.ndarray:
    r"""Gravity torques :math:`G(\theta) = \partial P/\partial\theta` (3,) [N m].

    ``G1 = -g [(m1/2 + m2 + m3) l1 cos th1 + m2 l2/2 cos(th1+th2) + m3 l3/2 cos(th1+th3)]``,
    ``G2 = -m2 g l2/2 cos(th1+th2)``, ``G3 = -m3 g l3/2 cos(th1+th3)``.
    """
    if params.robot != PAPER:
        return params.tree.gravity_torque(theta)
    t1, t2, t3 = _floats(theta)
    g1, g2, g3 = params._dyn[7:10]
    c12, c13 = cos(t1 + t2), cos(t1 + t3)
    return np.array((-(g1 * cos(t1) + g2 * c12 + g3 * c13), -g2 * c12, -g3 * c13))


def friction(theta_dot, params: RobotParams) -> np.ndarray:
    r"""Viscous joint friction [N m].

    :math:`F_v = [b_1\dot\theta_1, b_2\dot\theta_2, b_3\dot\theta_3]` on the joint rates.
    """
    if params.robot != PAPER:
        return params.tree.friction(theta_dot)
    w1, w2, w3 = _floats(theta_dot)
    return np.array((params.b1 * w1, params.b2 * w2, params.b3 * w3))


# ------------------------------------------------------------------------------- hot path
def _accel(k, t1, w1, t2, w2, t3, w3, T1, T2):
    """Joint accelerations ``M^{-1}(S u - C - G - F)`` as three floats (no checks)."""
    p1, a2, a3, h2, h3, d2, d3, g1, g2, g3, b1, b2, b3 = k
    c2 = cos(t2)
    s2 = sin(t2)
    c3 = cos(t3)
    s3 = sin(t3)
    c12 = cos(t1 + t2)
    c13 = cos(t1 + t3)
    m12 = d2 + h2 * c2
    m13 = d3 + h3 * c3
    w11 = w1 * w1
    # r = S u - C - G - F_v
    r1 = (T1 + a2 * s2 * w2 * (w1 + 0.5 * w2) + a3 * s3 * w3 * (w1 + 0.5 * w3)
          + g1 * cos(t1) + g2 * c12 + g3 * c13 - b1 * w1)
    r2 = T2 - h2 * s2 * w11 + g2 * c12 - b2 * w2
    r3 = -h3 * s3 * w11 + g3 * c13 - b3 * w3
    k2 = m12 / d2
    k3 = m13 / d3
    q1 = (r1 - k2 * r2 - k3 * r3) / (p1 + a2 * c2 + a3 * c3 - k2 * m12 - k3 * m13)
    return q1, (r2 - m12 * q1) / d2, (r3 - m13 * q1) / d3


def x_dot(x, u, params: RobotParams) -> np.ndarray:
    r"""State derivative :math:`\dot x = f(x) + g(x) u` (paper eq. 17), shape ``(6,)``.

    Parameters
    ----------
    x : array_like, shape (6,)
        ``[th1, dth1, th2, dth2, th3, dth3]`` [rad, rad/s]. Not validated (hot path).
    u : array_like, shape (2,)
        ``[T1, T2]`` [N m]. Not validated (hot path).
    params : RobotParams
    """
    if params.robot != PAPER:
        return params.tree.x_dot(x, u)
    t1, w1, t2, w2, t3, w3 = _floats(x)
    T1, T2 = _floats(u)
    q1, q2, q3 = _accel(params._dyn, t1, w1, t2, w2, t3, w3, T1, T2)
    return np.array((w1, q1, w2, q2, w3, q3))


def f_g(x, params: RobotParams):
    r"""Drift and input matrix of :math:`\dot x = f(x) + g(x) u` (paper eqs. 17-19).

    Returns
    -------
    f : ndarray, shape (6,)
        ``x_dot(x, 0)``, including friction (the paper's eq. 16 omits it in the last row).
    g : ndarray, shape (6, 2)
        Rows 1, 3, 5 are the first two columns of :math:`M^{-1}`; rows 0, 2, 4 are zero.
    """
    if params.robot != PAPER:
        return params.tree.f_g(x)
    t1, w1, t2, w2, t3, w3 = _floats(x)
    k = params._dyn
    q1, q2, q3 = _accel(k, t1, w1, t2, w2, t3, w3, 0.0, 0.0)
    _p1, a2, a3, h2, h3, d2, d3 = k[:7]
    c2, c3 = cos(t2), cos(t3)
    m12 = d2 + h2 * c2
    m13 = d3 + h3 * c3
    k2, k3 = m12 / d2, m13 / d3
    inv_s = 1.0 / (_p1 + a2 * c2 + a3 * c3 - k2 * m12 - k3 * m13)
    n12 = -k2 * inv_s
    g = np.array(((0.0, 0.0), (inv_s, n12), (0.0, 0.0), (n12, 1.0 / d2 + k2 * k2 * inv_s),
                  (0.0, 0.0), (-k3 * inv_s, k2 * k3 * inv_s)))
    return np.array((w1, q1, w2, q2, w3, q3)), g


def linearize(x, u, params: RobotParams):
    r"""Exact Jacobians of :math:`\dot x = f(x) + g(x)u` at ``(x, u)`` (paper eqs. 20-22).

    :math:`A = \partial(f + g u)/\partial x` and :math:`B = g(x)`. With
    :math:`\ddot\theta = M^{-1} r`, :math:`r = S u - C - G - F_v`:

    .. math:: \frac{\partial\ddot\theta}{\partial\theta_j}
              = M^{-1}\Big(-\frac{\partial C}{\partial\theta_j}
                - \frac{\partial G}{\partial\theta_j}
                - \frac{\partial M}{\partial\theta_j}\ddot\theta\Big),\qquad
              \frac{\partial\ddot\theta}{\partial\dot\theta}
              = -M^{-1}\Big(\frac{\partial C}{\partial\dot\theta} + \operatorname{diag}(b)\Big).

    Parameters
    ----------
    x : array_like, shape (6,)
        Operating state (not validated; hot path).
    u : array_like, shape (2,)
        Operating input (not validated; hot path).
    params : RobotParams

    Returns
    -------
    A : ndarray, shape (6, 6)
    B : ndarray, shape (6, 2)
    """
    if params.robot != PAPER:
        return params.tree.linearize(x, u)
    if _kernels.is_compiled():
        return _kernels.compiled_module().linearize(params, x, u)
    t1, w1, t2, w2, t3, w3 = _floats(x)
    T1, T2 = _floats(u)
    return _jacobians(params._dyn, t1, w1, t2, w2, t3, w3, T1, T2)


def _jacobians(k, t1, w1, t2, w2, t3, w3, T1, T2):
    """``(A, B)`` of :func:`linearize` from the model constants ``k`` and plain floats (no checks;
    also compiled as it is by :mod:`.compiled`)."""
    p1, a2, a3, h2, h3, d2, d3, g1, g2, g3, b1, b2, b3 = k
    s1 = sin(t1)
    c1 = cos(t1)
    c2 = cos(t2)
    s2 = sin(t2)
    c3 = cos(t3)
    s3 = sin(t3)
    s12 = sin(t1 + t2)
    c12 = cos(t1 + t2)
    s13 = sin(t1 + t3)
    c13 = cos(t1 + t3)
    m12 = d2 + h2 * c2
    m13 = d3 + h3 * c3
    k2 = m12 / d2
    k3 = m13 / d3
    inv_s = 1.0 / (p1 + a2 * c2 + a3 * c3 - k2 * m12 - k3 * m13)
    inv_d2 = 1.0 / d2
    inv_d3 = 1.0 / d3
    # Entries of the symmetric M^{-1} (Schur complement on the (2,3) block, M23 = 0).
    n11 = inv_s
    n12 = -k2 * inv_s
    n13 = -k3 * inv_s
    n22 = inv_d2 + k2 * k2 * inv_s
    n23 = k2 * k3 * inv_s
    n33 = inv_d3 + k3 * k3 * inv_s

    w11 = w1 * w1
    a2s2 = a2 * s2
    a3s3 = a3 * s3
    g2s12 = g2 * s12
    g3s13 = g3 * s13
    # accelerations
    r1 = (T1 + a2s2 * w2 * (w1 + 0.5 * w2) + a3s3 * w3 * (w1 + 0.5 * w3)
          + g1 * c1 + g2 * c12 + g3 * c13 - b1 * w1)
    r2 = T2 - h2 * s2 * w11 + g2 * c12 - b2 * w2
    r3 = -h3 * s3 * w11 + g3 * c13 - b3 * w3
    q1 = n11 * r1 + n12 * r2 + n13 * r3
    q2 = n12 * r1 + n22 * r2 + n23 * r3
    q3 = n13 * r1 + n23 * r2 + n33 * r3

    # Columns D_j = dr/dx_j - (dM/dx_j) q, j over x = [th1, dth1, th2, dth2, th3, dth3].
    # th1: M does not depend on th1, C neither; only gravity.
    e1 = -(g1 * s1 + g2s12 + g3s13)
    e2 = -g2s12
    e3 = -g3s13
    # dth1
    f1 = a2s2 * w2 + a3s3 * w3 - b1
    f2 = -a2s2 * w1
    f3 = -a3s3 * w1
    # th2 (D3 = 0)
    hs2 = h2 * s2
    j1 = a2 * c2 * w2 * (w1 + 0.5 * w2) - g2s12 + a2s2 * q1 + hs2 * q2
    j2 = -h2 * c2 * w11 - g2s12 + hs2 * q1
    # dth2 (D2 = -b2, D3 = 0)
    k1 = a2s2 * (w1 + w2)
    # th3 (D2 = 0)
    hs3 = h3 * s3
    l1 = a3 * c3 * w3 * (w1 + 0.5 * w3) - g3s13 + a3s3 * q1 + hs3 * q3
    l3 = -h3 * c3 * w11 - g3s13 + hs3 * q1
    # dth3 (D2 = 0, D3 = -b3)
    o1 = a3s3 * (w1 + w3)

    A = np.array((
        0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
        n11 * e1 + n12 * e2 + n13 * e3, n11 * f1 + n12 * f2 + n13 * f3,
        n11 * j1 + n12 * j2, n11 * k1 - n12 * b2, n11 * l1 + n13 * l3, n11 * o1 - n13 * b3,
        0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
        n12 * e1 + n22 * e2 + n23 * e3, n12 * f1 + n22 * f2 + n23 * f3,
        n12 * j1 + n22 * j2, n12 * k1 - n22 * b2, n12 * l1 + n23 * l3, n12 * o1 - n23 * b3,
        0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        n13 * e1 + n23 * e2 + n33 * e3, n13 * f1 + n23 * f2 + n33 * f3,
        n13 * j1 + n23 * j2, n13 * k1 - n23 * b2, n13 * l1 + n33 * l3, n13 * o1 - n33 * b3,
    )).reshape(6, 6)
    B = np.array((0.0, 0.0, n11, n12, 0.0, 0.0, n12, n22, 0.0, 0.0, n13, n23)).reshape(6, 2)
    return A, B


# --------------------------------------------------------------------------- equilibria
def equilibrium_torque(theta, params: RobotParams) -> np.ndarray:
    """Actuator torques ``[T1, T2] = [G1, G2]`` [N m] that hold the angles ``theta`` at rest.

    The robot stays at rest only if the passive joint is also in equilibrium, see
    :func:`is_passive_equilibrium`; otherwise link 3 swings regardless of ``T1``, ``T2``.
    """
    if params.robot != PAPER:
        return params.tree.equilibrium_torque(theta)
    return gravity(theta, params)[:2].copy()


def passive_joint_residual(theta, params: RobotParams) -> float:
    """Gravity torque on the passive joint at rest, ``G3 = -m3 g l3/2 cos(th1+th3)`` [N m].

    It is zero iff link 3 is vertical (``th1 + th3 = pi/2 mod pi``); the paper's setpoints
    ``[pi/a, 2 pi/a, pi/2 - pi/a]`` satisfy this for every ``a``.
    """
    if params.robot != PAPER:                  # another robot: its largest passive residual
        residual = params.tree.passive_residual(theta)
        return float(residual[np.argmax(np.abs(residual))]) if len(residual) else 0.0
    t1, _t2, t3 = _floats(theta)
    return -params._dyn[9] * cos(t1 + t3)


def is_passive_equilibrium(theta, params: RobotParams, tol: float = 1e-9) -> bool:
    """Whether ``theta`` can be held at rest with joint 3 unactuated: ``|G3| <= tol`` [N m]."""
    return abs(passive_joint_residual(theta, params)) <= tol


# ------------------------------------------------------------------------------ energy
def com_positions(theta, params: RobotParams) -> np.ndarray:
    """Centres of mass of links 1, 2, 3 in the world frame, shape ``(3, 2)`` rows ``(x, y)`` [m].

    Pivot at ``(0, H)``, ``H = l1 + l2``; links 2 and 3 hinge at the distal end of link 1.
    """
    if params.robot != PAPER:
        return params.tree.com_positions(theta)
    t1, t2, t3 = _floats(theta)
    p = params
    H = p.l1 + p.l2
    ex, ey = p.l1 * cos(t1), H - p.l1 * sin(t1)
    return np.array((
        (0.5 * ex, H - 0.5 * p.l1 * sin(t1)),
        (ex + 0.5 * p.l2 * cos(t1 + t2), ey - 0.5 * p.l2 * sin(t1 + t2)),
        (ex + 0.5 * p.l3 * cos(t1 + t3), ey - 0.5 * p.l3 * sin(t1 + t3)),
    ))


def kinetic_energy(x, params: RobotParams) -> float:
    r"""Kinetic energy :math:`\tfrac12\dot\theta^T M(\theta)\dot\theta` [J]."""
    if params.robot != PAPER:
        return params.tree.kinetic_energy(x)
    t1, w1, t2, w2, t3, w3 = _floats(x)
    p1, a2, a3, h2, h3, d2, d3 = params._dyn[:7]
    c2, c3 = cos(t2), cos(t3)
    return (0.5 * (p1 + a2 * c2 + a3 * c3) * w1 * w1 + 0.5 * d2 * w2 * w2 + 0.5 * d3 * w3 * w3
            + (d2 + h2 * c2) * w1 * w2 + (d3 + h3 * c3) * w1 * w3)


def potential_energy(theta, params: RobotParams) -> float:
    """Gravitational potential energy ``g sum_i m_i y_i`` [J].

    Zero reference: ``y = 0`` is the level ``H = l1 + l2`` below the pivot (the paper's
    frame, eqs. A.3, A.5, A.7). Hanging straight down at rest is the minimum.
    """
    if params.robot != PAPER:
        return params.tree.potential_energy(theta)
    ys = com_positions(theta, params)[:, 1]
    p = params
    return p.g * (p.m1 * ys[0] + p.m2 * ys[1] + p.m3 * ys[2]).item()


def energy(x, params: RobotParams) -> float:
    """Total mechanical energy, kinetic plus potential (see :func:`potential_energy`) [J].

    Along solutions, ``dE/dt = T1 dth1 + T2 dth2 - (b1 dth1^2 + b2 dth2^2 + b3 dth3^2)``.
    """
    if params.robot != PAPER:
        return params.tree.energy(x)
    x = _floats(x)
    return kinetic_energy(x, params) + potential_energy((x[0], x[2], x[4]), params)
