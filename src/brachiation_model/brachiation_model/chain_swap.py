r"""Hand-over of a serial planar chain: the same robot hanging from its other end, and the catch.

A brachiating serial chain (AcroMonk, RicMonk: a passive hook at each end) hangs from one
gripper; after a catch and a release it hangs from the other one. :func:`reverse_chain` builds
the :class:`~brachiation_model.planar_tree.PlanarTree` of the robot hanging from the other end
(the generalisation of the paper robot's :func:`~brachiation_model.hybrid.swapped_params`), and
the linear maps of states and torques between the two descriptions.

Reversal. Every link keeps its body frame (the one it has at ``q = 0`` of the given tree), so
the absolute link angles :math:`\varphi = A q` are physical and shared by both descriptions.
Link ``k'`` of the reversed chain is link ``n-1-k'`` of the given one; its root joint sits at
the grasping site ``G`` of the given chain's last link (``q' = 0`` is the same pose as
``q = 0``, the planar origin moved to ``G``). With all reversed axes ``+n``,

.. math::
    q'_0 = \varphi_{n-1} = \sum_j s_j q_j, \qquad
    q'_{k'} = \varphi_{n-1-k'} - \varphi_{n-k'} = -s_{n-k'}\, q_{n-k'} \quad (k' \ge 1),

the same for the rates; the internal joint ``k'`` is the given joint ``n-k'`` (same motor,
damping and limit, opposite sign: :math:`u' = -s\,u`), the new root joint takes the given root
joint's actuation and damping (the two hooks taken as alike). Positions, velocities and the
kinetic energy of every point are unchanged (tested); applied twice the map is the identity.

Catch (rigid inelastic impact at a site ``B`` on the chain, like
:func:`~brachiation_model.hybrid.impact_state`):
:math:`M(\dot q^+ - \dot q^-) = J_B^T\lambda`, :math:`J_B\dot q^+ = 0`, one saddle-point
solve; :math:`J_B = \partial p_B/\partial q` is exact (:func:`site_jacobian`).

Imports only numpy.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ModelInputError
from .planar_tree import PlanarLink, PlanarTree

__all__ = ['ChainSwap', 'reverse_chain', 'site_jacobian', 'site_velocity', 'catch_impact']

_S = np.array(((0.0, -1.0), (1.0, 0.0)))   # rotation by +90 deg in (e1, e2)


def site_jacobian(tree: PlanarTree, q, name: str) -> np.ndarray:
    r""":math:`J = \partial p/\partial q` of a named site, shape ``(2, N)`` [m/rad].

    With :math:`p = c_0 + \sum_k R(\varphi_k) v_k` and :math:`\varphi = A q`:
    :math:`J = \sum_k S R(\varphi_k) v_k\, A_{k,:}` (``S`` the rotation by +90 deg).
    """
    body, offset = tree.sites[name]
    _c0, v = tree._chain_vectors(body, offset)
    phi = tree.link_angles(q)
    c, s = np.cos(phi), np.sin(phi)
    rotated = np.stack((c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]), 1)   # (N, 2)
    return (rotated @ _S.T).T @ tree.A


def site_velocity(tree: PlanarTree, x, name: str) -> np.ndarray:
    """Planar velocity ``J(q) dq`` of a named site [m/s]."""
    x = np.asarray(x, dtype=float)
    return site_jacobian(tree, x[0::2], name) @ x[1::2]


def catch_impact(tree: PlanarTree, x, site: str) -> tuple:
    r"""The rigid inelastic catch at ``site``: ``(x_plus, energy_lost_j)``.

    Solves :math:`\begin{pmatrix} M & -J^T \\ J & 0\end{pmatrix}
    \begin{pmatrix}\dot q^+\\ \lambda\end{pmatrix} = \begin{pmatrix} M\dot q^-\\ 0\end{pmatrix}`;
    the angles are unchanged, the site is at rest afterwards.

    Raises
    ------
    ModelInputError
        If the saddle-point matrix is singular (the site's Jacobian rank deficient).
    """
    x = np.asarray(x, dtype=float)
    q, dq = x[0::2], x[1::2]
    n = tree.n
    mass = tree.mass_matrix(q)
    jac = site_jacobian(tree, q, site)
    kkt = np.zeros((n + 2, n + 2))
    kkt[:n, :n] = mass
    kkt[:n, n:] = -jac.T
    kkt[n:, :n] = jac
    if np.linalg.matrix_rank(jac, tol=1e-9) < 2:
        raise ModelInputError(f'catch at {site!r}: its Jacobian is rank deficient (full reach)')
    rhs = np.concatenate((mass @ dq, np.zeros(2)))
    x_plus = x.copy()
    x_plus[1::2] = np.linalg.solve(kkt, rhs)[:n]
    lost = tree.kinetic_energy(x) - tree.kinetic_energy(x_plus)
    return x_plus, max(float(lost), 0.0)


@dataclass(frozen=True, eq=False)
class ChainSwap:
    """A serial chain described from its other end, and the maps into that description.

    Attributes
    ----------
    tree : PlanarTree
        The robot hanging from the former free gripper (planar origin at that gripper).
    grasping, free : str
        Its grasping site (the given tree's free one) and its free site (the given grasping one).
    state_map : ndarray, shape (2N, 2N)
        ``x' = state_map @ x`` (constant: the map is linear).
    input_map : ndarray, shape (M, M)
        ``u' = input_map @ u`` (a signed permutation).
    origin : ndarray, shape (2,)
        The new planar origin in the given tree's planar frame [m].
    """

    tree: PlanarTree
    grasping: str
    free: str
    state_map: np.ndarray
    input_map: np.ndarray
    origin: np.ndarray

    def state(self, x) -> np.ndarray:
        """The state ``x`` of the given description in the reversed one."""
        return self.state_map @ np.asarray(x, dtype=float)

    def input(self, u) -> np.ndarray:
        """Actuator torques of the given description in the reversed one [N m]."""
        return self.input_map @ np.asarray(u, dtype=float)


def reverse_chain(tree: PlanarTree, grasping: str, free: str) -> ChainSwap:
    """The chain ``tree`` hanging from its site ``free`` instead of ``grasping`` (module docstring).

    Parameters
    ----------
    tree : PlanarTree
        A serial chain (``parents[i] = i - 1``) whose root joint is at ``grasping``.
    grasping, free : str
        Sites: the holding gripper (at the root joint) and the gripper on the last link.

    Raises
    ------
    ModelInputError
        If the tree is not a serial chain, the sites are not on its first / last link, or the
        grasping site is not at the root joint.
    """
    n = tree.n
    if tree.parents != tuple(range(-1, n - 1)):
        raise ModelInputError(f'reverse_chain needs a serial chain, got parents {tree.parents}')
    if grasping not in tree.sites or free not in tree.sites:
        raise ModelInputError(f'unknown site {grasping!r} or {free!r}')
    q0 = np.zeros(n)
    if tree.sites[free][0] != n - 1 or tree.sites[grasping][0] not in (-1, 0):
        raise ModelInputError('the free gripper must be on the last link, the grasping one at '
                              'the root')
    joints = tree.joint_positions(q0)                    # world, at q = 0 (frames aligned)
    if not np.allclose(tree.site_position(q0, grasping), joints[0], atol=1e-12):
        raise ModelInputError(f'{grasping!r} is not at the root joint')
    origin = tree.site_position(q0, free)
    coms = tree.com_positions(q0)
    links = []
    prev_joint = origin
    for new in range(n):
        old = n - 1 - new
        joint_world = origin if new == 0 else joints[old + 1]
        # the motor of old joint (old + 1) drives new joint `new`; the root takes the old root's
        source = tree.links[0] if new == 0 else tree.links[old + 1]
        links.append(PlanarLink(
            name=source.name, parent=new - 1,
            joint_position=tuple(joint_world - (prev_joint if new > 0 else origin)),
            com=tuple(coms[old] - joint_world), mass=float(tree.masses[old]),
            inertia=float(tree.inertias[old]), damping=source.damping,
            actuated=source.actuated, effort_limit=source.effort_limit, axis_sign=1))
        prev_joint = joint_world
    new_joint_world = [origin] + [joints[n - new] for new in range(1, n)]
    sites = {}
    for name, (body, offset) in tree.sites.items():
        world = tree.point_position(q0, body, offset)
        if body < 0:
            sites[name] = (-1, tuple(world - origin))
        else:
            new = n - 1 - body
            sites[name] = (new, tuple(world - new_joint_world[new]))
    reversed_tree = PlanarTree(links, gravity=tree.gravity, sites=sites,
                               name=f'{tree.name}_reversed')
    state_map = np.zeros((2 * n, 2 * n))
    for d in (0, 1):                                     # angles, rates
        state_map[d, d::2] = tree.A[n - 1]
        for new in range(1, n):
            state_map[2 * new + d, 2 * (n - new) + d] = -tree.links[n - new].axis_sign
    input_map = np.zeros((tree.m, tree.m))
    for col_new, new in enumerate(reversed_tree.actuated):
        old = 0 if new == 0 else n - new
        sign = tree.links[old].axis_sign if new == 0 else -tree.links[old].axis_sign
        if new == 0:
            raise ModelInputError('an actuated root joint (a wrist motor) cannot be reversed: '
                                  'its torque acts on the bar, not between two links')
        input_map[col_new, tree.actuated.index(old)] = sign
    return ChainSwap(tree=reversed_tree, grasping=free, free=grasping, state_map=state_map,
                     input_map=input_map, origin=np.asarray(origin, dtype=float))
